"""hexsim.synthetic, the tests' and benchmarks' synthetic inputs, runs without the simulator."""

from __future__ import annotations

import subprocess
import sys

MODULES = ("draw", "slips", "sensor_streams", "slope_streams", "artefact_fuzz", "robots")


def test_the_synthetic_inputs_do_not_import_mujoco() -> None:
    code = ("import sys\n"
            + "".join(f"import hexsim.synthetic.{m}\n" for m in MODULES)
            + "print(','.join(m for m in ('mujoco', 'matplotlib') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
