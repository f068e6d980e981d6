"""The paper's measured numbers (Tables 1-5), keyed by leg position (see
:mod:`hexsim.experiment.scenario.legs`): shown beside ours only for a robot whose legs map onto
them."""

from __future__ import annotations

PAPER_SIGMA: dict[str, dict[str, tuple[float, float]]] = {
    # Tables 1-4: condition -> leg position -> (sigma_roll, sigma_pitch) [deg]
    "none": {"front left": (3.65, 4.02), "front right": (4.75, 5.21),
             "middle left": (3.45, 4.12), "middle right": (4.89, 4.76),
             "rear left": (7.58, 8.93), "rear right": (5.51, 6.96)},
    "orientation": {"front left": (1.03, 3.19), "front right": (1.58, 2.36),
                    "middle left": (1.55, 3.09), "middle right": (1.00, 2.65),
                    "rear left": (2.26, 2.26), "rear right": (3.01, 2.80)},
    "tips": {"front left": (1.76, 3.17), "front right": (1.30, 2.20),
             "middle left": (1.92, 1.59), "middle right": (1.70, 2.65),
             "rear left": (1.28, 2.08), "rear right": (1.75, 1.38)},
    "both": {"front left": (1.74, 2.73), "front right": (1.02, 1.65),
             "middle left": (1.27, 2.07), "middle right": (1.57, 1.82),
             "rear left": (1.72, 2.63), "rear right": (1.37, 1.48)},
}
PAPER_TREC: dict[str, dict[str, tuple[float, float]]] = {
    # Table 5: leg position -> condition -> (t_rec [s], attempts)
    "front left": {"both": (0.85, 1.0), "tips": (1.06, 1.3), "orientation": (1.53, 1.6)},
    "front right": {"both": (0.89, 1.0), "tips": (1.16, 1.0), "orientation": (1.93, 1.6)},
    "middle left": {"both": (1.26, 1.0), "tips": (0.96, 1.3), "orientation": (1.92, 1.6)},
    "middle right": {"both": (0.52, 1.6), "tips": (1.66, 2.6), "orientation": (1.79, 2.0)},
    "rear left": {"both": (0.72, 1.6), "tips": (4.34, 3.6), "orientation": (1.87, 2.0)},
    "rear right": {"both": (1.49, 1.3), "tips": (2.99, 3.0), "orientation": (1.96, 1.6)},
}
PAPER_TREC_MAX_BOTH = max(v["both"][0] for v in PAPER_TREC.values())
"""The paper's slowest mean t_rec with both constraints (Table 5, rear right: 1.49 s) [s]."""
