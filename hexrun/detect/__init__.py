"""Slip detection: the ground plane that L is measured against (:mod:`hexrun.detect.ground`)
and the supporting feet tracked along the gait cycle (:mod:`hexrun.detect.tracker`)."""
