"""Slip detection: the detector protocol and its combine rule (:mod:`hexrun.detect.detector`),
the M_constr test (:mod:`hexrun.detect.constraints`) and the supporting-feet tracker
(:mod:`hexrun.detect.tracking`: phase, contact schedule and pair monitor in
:mod:`hexrun.detect.phase`, :mod:`hexrun.detect.schedule`, :mod:`hexrun.detect.pairs`), and
the ground plane that L is measured against (:mod:`hexrun.detect.ground`), and the robot's own
motion the detectors judge against (:mod:`hexrun.detect.contacts`: the supporting feet by
their heights; :mod:`hexrun.detect.motion`: the body twist and each cuboid's allowance)."""

from hexrun.detect.constraints import ConstraintsDetector as ConstraintsDetector
from hexrun.detect.detector import Detection as Detection
from hexrun.detect.detector import Detector as Detector
from hexrun.detect.detector import Sample as Sample
from hexrun.detect.detector import Verdict as Verdict
from hexrun.detect.detector import combine as combine
from hexrun.detect.tracking import TrackingDetector as TrackingDetector
