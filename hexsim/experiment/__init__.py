"""The closed-loop slip experiment, by job: ``scenario`` (the event, the trials, where the
event lies, which legs are where), ``run`` (one episode, what a run returns, the protocols in
parallel processes), ``analysis`` (the metrics, the paper's numbers) and ``report`` (summary,
tables, figures, the output folder, frame strips); :mod:`.pipeline` is the whole experiment
behind ``hexcache experiment`` and :mod:`.settings` reads the world from the config."""

from hexsim.experiment.pipeline import run_experiment as run_experiment
from hexsim.experiment.pipeline import run_library as run_library
from hexsim.experiment.pipeline import run_randomised_experiment as run_randomised_experiment
from hexsim.experiment.report.files import load_result as load_result
from hexsim.experiment.report.files import write_report as write_report
from hexsim.experiment.run.protocol import ExperimentResult as ExperimentResult
from hexsim.experiment.run.protocol import Outcome as Outcome
from hexsim.experiment.run.protocol import Protocol as Protocol
from hexsim.experiment.run.protocol import make_setup as make_setup
from hexsim.experiment.run.protocol import run_protocol as run_protocol
from hexsim.experiment.run.protocol import setup_for as setup_for
from hexsim.experiment.run.randomised import Randomised as Randomised
from hexsim.experiment.run.runner import Episode as Episode
from hexsim.experiment.run.runner import Setup as Setup
from hexsim.experiment.run.runner import measure_footholds as measure_footholds
from hexsim.experiment.run.runner import run_episode as run_episode
from hexsim.experiment.scenario.event import KINDS as KINDS
from hexsim.experiment.scenario.event import Scenario as Scenario
from hexsim.experiment.scenario.event import Timing as Timing
from hexsim.experiment.scenario.legs import leg_positions as leg_positions
from hexsim.experiment.scenario.legs import quick_legs as quick_legs
from hexsim.experiment.scenario.trial import Trial as Trial
from hexsim.experiment.settings import World as World
from hexsim.experiment.settings import world_from_config as world_from_config
