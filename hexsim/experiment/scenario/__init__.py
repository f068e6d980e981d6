"""What a run meets: the scenario library (the event and the experiment's timing), the trials
of a protocol, where an event lies for the robot (:mod:`.placement`) and which legs are where
(:mod:`.legs`)."""

from hexsim.experiment.scenario.event import DEFAULT_SCENARIOS as DEFAULT_SCENARIOS
from hexsim.experiment.scenario.event import KINDS as KINDS
from hexsim.experiment.scenario.event import Scenario as Scenario
from hexsim.experiment.scenario.event import Timing as Timing
from hexsim.experiment.scenario.trial import Trial as Trial
