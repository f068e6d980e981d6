"""The stabiliser: what the robot's control loop calls on every sensor update.

Each call returns a :class:`~hexrun.decision.Decision` and never raises. A state machine
(:class:`~hexrun.decision.Mode`, one handler per state): while walking the detectors
(:mod:`hexrun.detect`) judge each sample and Algorithm 1 fills the list A; on a detection
Algorithm 2 makes one planning attempt per call (:mod:`hexrun.recovery.attempt`) until the
state is inside M_constr again, or gives up (a terminal ``fault``). docs/runtime.md, "States".
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from typing import Concatenate, ParamSpec

import numpy as np

from hexrun.artefact.cache import StableCache
from hexrun.artefact.compat import runtime_cloud, runtime_scaled
from hexrun.config import RuntimeConfig
from hexrun.cycle import cycle_sample_dt
from hexrun.decision import AttemptReport as AttemptReport
from hexrun.decision import Decision as Decision
from hexrun.decision import Kind as Kind
from hexrun.decision import Mode as Mode
from hexrun.detect.constraints import ConstraintsDetector
from hexrun.detect.detector import Detection, Detector, Sample, combine
from hexrun.detect.ground import GroundPlane
from hexrun.detect.limits import LearnRule
from hexrun.detect.motion import motion_of_cycle
from hexrun.detect.tracker import CycleTracker
from hexrun.detect.tracking import TrackingDetector
from hexrun.events import EventLog
from hexrun.geometry import quaternion_from_roll_pitch
from hexrun.kernels import use_compiled
from hexrun.model.constraints import ConstraintMap
from hexrun.model.support import SupportPredictor
from hexrun.recovery.attempt import RecoveryAttempts
from hexrun.recovery.clock import Clock, clock_or_default
from hexrun.recovery.effort import RecoveryEffort
from hexrun.recovery.state import RecoveryState
from hexrun.recovery.walk import CandidateWalk
from hexrun.sensing import SensorState, check_joints, check_quaternion, check_time, finite_or_nan
from hexrun.stable_list.pools import PhasePools
from hexrun.stable_list.populate import StableList

_JOINT_SLACK = 0.05  # [rad] beyond the URDF limits a reading is implausible
_FACETS_EVERY_S = 0.1  # [s] the ground estimate's facets are predicted this often at most

_P = ParamSpec("_P")


def _never_raises(method: Callable[Concatenate[Stabiliser, float, _P], Decision]
                  ) -> Callable[Concatenate[Stabiliser, float, _P], Decision]:
    """An entry point of the control loop: any exception becomes a ``fault`` decision."""

    @functools.wraps(method)
    def guarded(self: Stabiliser, t: float, *args: _P.args, **kwargs: _P.kwargs) -> Decision:
        try:
            return method(self, t, *args, **kwargs)
        except Exception as exc:  # never into the control loop
            return self._fault(finite_or_nan(t),
                               f"internal error: {type(exc).__name__}: {exc}")

    return guarded


class Stabiliser:
    """Slip detection, the stable list (Algorithm 1) and recovery (Algorithm 2).

    Args:
        cache: the loaded artefact (:func:`hexrun.load`).
        config: run-time parameters (mode, r, k, list length, budget, speeds, seed, ...);
            the lengths it leaves out (None) are derived from the artefact's foot reach.
        log: event log (default: in memory only).
        constraints: the constraint map of the robot's config (``build_robot(config).cmap``);
            the artefact's constraints must match it (:mod:`hexrun.artefact.compat`). None: only the
            mode is checked.
        clock: what recovery is timed by -- the planning cap ``plan_budget_s``, the
            attempts' reported times: a callable returning seconds (None:
            :func:`time.perf_counter`, the robot's wall time); a simulator passes a modelled
            board's (:mod:`hexrun.recovery.clock`, docs/runtime.md "The planning clock").

    Raises:
        ConstraintMismatchError: the artefact was built for other constraints (and
            ``config.on_constraint_mismatch`` is "refuse").
        ArtefactValueError: no point of P is inside the runtime's M_stable, or a length is
            unset and the artefact stores no foot reach.
    """

    def __init__(self, cache: StableCache, config: RuntimeConfig | None = None, *,
                 log: EventLog | None = None, constraints: ConstraintMap | None = None,
                 clock: Clock | None = None) -> None:
        self.cache = cache
        self.config = cfg = runtime_scaled(cache, config or RuntimeConfig())
        self.clock = clock_or_default(clock)
        cloud = runtime_cloud(cache, cfg, constraints)
        self.log = log or EventLog()
        self.cmap, self.points, self.index, self.notes = cloud
        self._rng = np.random.default_rng(cfg.seed)
        self._pools = PhasePools.configured(self.index, cache.cycle_q, cfg)
        self.stable_list = self._new_list()
        walk = CandidateWalk(self.stable_list, self.points, self.index, cache.model,
                             self.cmap.constraints, cfg)
        # the margin is asked of the targets (P), not of every state on the way to one
        plan_cmap = self.cmap.with_margin(0.0)
        self._effort = RecoveryEffort(cfg, plan_cmap, cache.check_step)
        self._attempts = RecoveryAttempts(cache.model, self.cmap, plan_cmap, cache.check_step,
                                          walk, self._effort, cfg, self.log, self.clock)
        self._tracker = CycleTracker(
            cache.model, cache.cycle_q, travel_limit=cfg.track_travel,
            speed_limit=cfg.track_speed, rate_samples=cfg.track_rate_samples,
            arm_samples=cfg.track_arm_samples, contact_tol=self.cmap.support.contact_tol,
            sample_dt=cycle_sample_dt(cache.cycle_time, cache.cycle_period),
            kernels=cfg.kernels, learn=LearnRule(
                cfg.track_learn_cycles, cfg.track_learn_quantile, cfg.track_learn_margin)
            if cfg.track_limits == "learnt" else None)
        self._learning = self._tracker.learning
        self.ground = GroundPlane(enabled=cfg.estimate_ground,
                                  time_constant=cfg.ground_time_constant,
                                  rate_limit=cfg.ground_rate_limit, max_tilt=cfg.ground_tilt_max)
        self._tracking = TrackingDetector(self._tracker) \
            if cfg.track_detection and self.cmap.constraints.mode != "orientation" else None
        dt = self._tracker.sample_dt  # a cycle without a pace has no stance duration
        self._motion = motion_of_cycle(
            self._tracker.schedule, self.cmap.constraints.centres_in_local,
            dt * len(cache.cycle_q), compiled=use_compiled(cfg.kernels)) \
            if cfg.motion_relative and dt is not None else None
        if self._motion is not None:
            self._tracker.contacts = self._motion.contacts
        self._constraints = ConstraintsDetector(self.cmap, self._motion)
        self._detectors = self._build_detectors()
        self._lower = np.asarray(cache.model.lower) - _JOINT_SLACK  # plausible readings
        self._upper = np.asarray(cache.model.upper) + _JOINT_SLACK
        self._ground_support = SupportPredictor(cache.model.n_legs, self.cmap.support.contact_tol)
        self._sensors = SensorState()
        self._tilt = (0.0, 0.0)  # [rad] B about L at the latest call (the heights' frame)
        self._recovery = RecoveryState()
        self._mode = Mode.WALKING
        self._handlers: dict[Mode, Callable[[float], Decision]] = {
            Mode.WALKING: self._walking, Mode.RECOVERING: self._recovering,
            Mode.EXECUTING: self._executing, Mode.SETTLING: self._settling,
            Mode.GAVE_UP: self._gave_up}

    def _build_detectors(self) -> list[Detector]:
        """The detectors the config switches on, in the order the ``detected`` event's
        ``by`` names them (a new detector: its module in :mod:`hexrun.detect` and a line
        here)."""
        detectors: list[Detector] = [self._constraints]
        if self._tracking is not None:  # track_detection, and a mode that constrains tips
            detectors.append(self._tracking)
        return detectors

    # ------------------------------------------------------------------ sensor inputs
    @_never_raises
    def on_joints(self, t: float, q: object) -> Decision:
        """A joint-angle sample (nq,) [rad] taken at ``t`` [s]."""
        s = self._sensors
        tf, why = check_time(t, s.t_joints)
        if why:
            return self._fault(tf, f"joints: {why}")
        reading = check_joints(q, self._lower, self._upper)
        if reading.reason:
            return self._fault(tf, f"joints: {reading.reason}")
        s.q, s.t_joints, s.new_joints = reading.value, tf, True  # type: ignore[assignment]
        s.tips = self.cache.model.tips_single(reading.value)  # (L, 3) in B [m]
        self._observe(tf, s.q)  # type: ignore[arg-type]
        return self._tick(tf)

    @_never_raises
    def on_imu(self, t: float, quaternion: object) -> Decision:
        """An IMU orientation sample, quaternion (w, x, y, z) of B in a gravity-aligned frame."""
        s = self._sensors
        tf, why = check_time(t, s.t_imu)
        if why:
            return self._fault(tf, f"IMU: {why}")
        reading = check_quaternion(quaternion)
        if reading.reason:
            return self._fault(tf, f"IMU: {reading.reason}")
        s.rp, s.t_imu, s.new_imu = reading.value, tf, True  # type: ignore[assignment]
        return self._tick(tf)

    @_never_raises
    def on_imu_roll_pitch(self, t: float, roll: float, pitch: float) -> Decision:
        """An IMU sample given as roll and pitch [rad] (the convention of hexrun)."""
        r, p = finite_or_nan(roll), finite_or_nan(pitch)
        if math.isnan(r) or math.isnan(p):
            return self._fault(finite_or_nan(t), f"IMU: roll {roll!r:.40} and pitch "
                               f"{pitch!r:.40} must be finite numbers")
        return self.on_imu(t, quaternion_from_roll_pitch(r, p))

    @_never_raises
    def on_path_done(self, t: float) -> Decision:
        """The executor finished the last ``recover`` path at ``t`` [s]; re-check next."""
        tf, why = check_time(t, -math.inf)
        if why:  # a NaN here would make every later sample look stale or fresh
            return self._fault(tf, f"path done: {why}")
        if self._mode is Mode.EXECUTING:
            self._mode = Mode.SETTLING
            self._recovery.t_done = tf
            self._effort.executed()
            self.log.emit(tf, "executed", plan_id=self._attempts.plan_id,
                          paths=self._effort.paths)
        s = self._sensors
        return self._tick(tf) if s.q is not None and s.rp is not None else \
            self._fault(tf, "waiting for sensors")

    def _observe(self, t: float, q: np.ndarray) -> None:
        """Run the cycle tracker on a new joint sample while walking (reset otherwise)."""
        s = self._sensors
        s.phase_index = None
        if self._mode is not Mode.WALKING:
            self._tracker.reset()
            if self._tracking is not None:
                self._tracking.forget()
            if self._motion is not None:  # the gait resumes where it paused
                self._motion.reset(keep_allowance=True)
            return
        if self._motion is not None:  # with the latest call's tilt about the ground
            self._motion.update(t, s.tips, *self._tilt)  # type: ignore[arg-type]
        if self._tracking is not None:
            verdict = self._tracking.observe(t, q, s.tips)  # type: ignore[arg-type]
            s.phase_index = verdict.phase_index
            if self._learning and not self._tracker.learning:  # the limits are learnt
                self._learning = False
                lim, learner = self._tracker.limits, self._tracker.learner
                self.log.emit(t, "limits_learnt", travel_mm=lim.travel * 1e3,
                              speed_mm_s=lim.speed * 1e3,
                              walked_s=learner.learnt_s if learner else 0.0)
            if verdict.armed:  # back on the cycle: the last recovery is over
                self._recovery.recent_slip = ()

    # ------------------------------------------------------------------ state machine
    def _tick(self, t: float) -> Decision:
        s = self._sensors
        if s.q is None or s.rp is None:
            return self._fault(t, "waiting for " + ("joints" if s.q is None else "IMU"))
        if t - s.t_joints > self.config.joint_timeout:
            return self._fault(t, f"joints stale ({t - s.t_joints:.3f} s old)")
        if t - s.t_imu > self.config.imu_timeout:
            return self._fault(t, f"IMU stale ({t - s.t_imu:.3f} s old)")
        return self._handlers[self._mode](t)

    def _walking(self, t: float) -> Decision:
        """The detectors judge the sample; none sees a slip: Algorithm 1, ``continue``."""
        s = self._sensors
        if not self.ground.known:
            self._learn_ground(s.q)  # type: ignore[arg-type]  # the first sample: on the ground
        sample = self._sample(t)
        detection = combine({d.name: d.check(sample) for d in self._detectors})
        if detection is None:
            self._learn_ground(s.q)  # type: ignore[arg-type]
            if s.new_joints:
                self.stable_list.populate(s.q, s.phase_index)
                s.new_joints = False
            return Decision(Kind.CONTINUE, t)
        self._detect(sample, detection)
        return dataclasses.replace(self._attempt(sample), detected=True)

    def _recovering(self, t: float) -> Decision:
        """Back inside M_constr by itself: ``resume``; else the next planning attempt."""
        sample = self._sample(t)
        if self._inside(sample):
            return self._resume(sample)
        return self._attempt(sample)

    def _executing(self, t: float) -> Decision:
        """The path's ``recover`` decision again, until the recovery's time is up."""
        if t - self._effort.t_detect < self.config.recovery_max_time:
            return self._recovery.plan  # type: ignore[return-value]
        return self._give_up(t, f"no recovery within {self.config.recovery_max_time:g} s "
                             "of the detection (the last path was not reported done)")

    def _settling(self, t: float) -> Decision:
        """After a path: wait for fresh samples, then ``resume`` or recover again."""
        s, r = self._sensors, self._recovery
        if s.t_joints <= r.t_done or s.t_imu <= r.t_done:
            return Decision(Kind.HOLD, t, reason="waiting for sensors after the path")
        sample = self._sample(t)
        if self._inside(sample):
            return self._resume(sample)
        v = self._constraints.violation(sample)
        off = self._effort.still_critical(sample.q, sample.roll, sample.pitch)
        self.log.emit(t, "still_critical", attempts=self._effort.attempts,
                      legs=[self.cache.model.leg_names[i] for i in np.flatnonzero(v.tips[0])],
                      tip_violation_m=v.tips[0], angle_violation_rad=v.angles[0],
                      unexplained_roll=off[0], unexplained_pitch=off[1])
        self._mode = Mode.RECOVERING
        return self._attempt(sample)

    def _gave_up(self, t: float) -> Decision:
        """The terminal decision again, until :meth:`reset`."""
        return dataclasses.replace(self._recovery.gave_up, t=t)  # type: ignore[type-var]

    # ------------------------------------------------------------------ steps
    def _sample(self, t: float) -> Sample:
        """The latest joints with the latest IMU tilt about the ground (B about L)."""
        s = self._sensors
        roll, pitch = self._tilt = self.ground.about_ground(*s.rp)  # type: ignore[misc]
        return Sample(t, s.q, s.tips, roll, pitch)  # type: ignore[arg-type]

    def _inside(self, sample: Sample) -> bool:
        """The sample is inside M_constr (the recovery is over)."""
        return self.cmap.contains_measured(sample.q, sample.roll, sample.pitch,
                                           tips_in_body=sample.tips_in_body)

    def _learn_ground(self, q: np.ndarray) -> None:
        """Feed a new IMU sample, with the resting facets of a joint sample at most
        ``_FACETS_EVERY_S`` older, to the ground estimate (only while stable, and at the
        very start). The facets need no margins: a predictor without them, at ~10 Hz."""
        s = self._sensors
        if not (self.ground.enabled and s.new_imu):
            return
        if s.facets is None or s.t_joints - s.t_facets >= _FACETS_EVERY_S:
            tips, com = self.cache.model.tips_and_com(q[None])
            s.facets = self._ground_support.predict(tips, com).facet_normal
            s.t_facets = s.t_joints
        self.ground.learn(s.t_imu, *s.rp, s.facets)  # type: ignore[misc]
        s.new_imu = False

    def _detect(self, sample: Sample, detection: Detection) -> None:
        """Log the detection and start a recovery of its legs."""
        v_all = self._constraints.violation(sample)
        v = v_all.masked(self.cmap.constraints.mode)
        outside = [int(i) for i in np.flatnonzero(v.tips[0] > 0)]
        angles = [n for n, e in zip(("roll", "pitch"), v.angles[0], strict=True) if e > 0]
        names = self.cache.model.leg_names
        tracking = detection.verdicts.get(TrackingDetector.name)
        ground = self.ground.ground_roll_pitch()
        self.log.emit(sample.t, "detected", legs=[names[i] for i in outside], angles=angles,
                      tracking_legs=[names[i] for i in tracking.legs] if tracking else [],
                      by=list(detection.by), roll=sample.roll, pitch=sample.pitch,
                      tip_violation_m=v_all.tips[0], angle_violation_rad=v_all.angles[0],
                      sets_in_list=len(self.stable_list),
                      ground_roll=ground[0], ground_pitch=ground[1])
        r = self._recovery
        # a detection before the robot is back on its cycle continues the last recovery
        r.slip_legs = r.recent_slip + tuple(i for i in detection.legs
                                            if i not in r.recent_slip)
        self._mode = Mode.RECOVERING
        self._effort.start(sample.t)
        self._attempts.start(r.slip_legs)

    def _attempt(self, sample: Sample) -> Decision:
        """Give up at a bound, else one planning attempt (a path: executing)."""
        why = self._effort.exhausted(sample.t)
        if why:
            return self._give_up(sample.t, why)
        d = self._attempts.next(sample.t, sample.q, sample.roll, sample.pitch)
        if d.kind is Kind.RECOVER:
            self._recovery.plan = dataclasses.replace(d, attempt=None)  # its repeats
            self._mode = Mode.EXECUTING
        return d

    def _give_up(self, t: float, why: str) -> Decision:
        """The terminal decision: hold the pose with a fault until :meth:`reset`."""
        e = self._effort
        reason = e.reason(t, why)
        self.log.emit(t, "gave_up", reason=reason, attempts=e.attempts, executed_paths=e.paths,
                      t_detect=e.t_detect, unexplained_roll=e.offset[0],
                      unexplained_pitch=e.offset[1])
        self._mode = Mode.GAVE_UP
        self._attempts.stop()
        self._recovery.gave_up = Decision(Kind.FAULT, t, reason=reason, t_detect=e.t_detect,
                                          planning_calls=e.attempts, executed_paths=e.paths,
                                          terminal=True)
        return self._recovery.gave_up

    def _resume(self, sample: Sample) -> Decision:
        """Back inside M_constr: the gait resumes at the slipped leg's lift-off (resume_phase
        "step_out", when the legs of the detection are known and lift off in the cycle) or
        at the cycle sample nearest c_current."""
        t, r = sample.t, self._recovery
        how = self.config.resume_phase
        idx = self._tracker.lift_off_index(r.slip_legs) if how == "step_out" else None
        if idx is None:
            d = np.linalg.norm(self.cache.cycle_q - sample.q, axis=1)
            idx, how = int(np.argmin(d)), "nearest"
        phase = float(self.cache.cycle_phase[idx])
        e = self._effort
        t_rec = t - e.t_detect
        r.recent_slip, r.slip_legs = r.slip_legs, ()
        self.log.emit(t, "resumed", t_rec_s=t_rec, attempts=e.attempts,
                      executed_paths=e.paths, phase=phase, phase_from=how)
        self._mode = Mode.WALKING
        self._attempts.stop()
        self._tracker.reset(idx, t + self.config.resume_blend)  # the gait goes on there
        self._sensors.new_joints = False
        return Decision(Kind.RESUME, t, phase=phase, reason=f"t_rec {t_rec:.3f} s",
                        t_detect=e.t_detect, planning_calls=e.attempts, executed_paths=e.paths)

    def _fault(self, t: float, reason: str) -> Decision:
        self.log.emit(t if math.isfinite(t) else math.nan, "fault", reason=reason)
        return Decision(Kind.FAULT, t, reason=reason)

    # ------------------------------------------------------------------ housekeeping
    @property
    def mode(self) -> Mode:
        """The state of the stabiliser (see :class:`~hexrun.decision.Mode`)."""
        return self._mode

    @property
    def cuboid_widening(self) -> np.ndarray | None:
        """(L, 2) how much wider along x and y of L each leg's M_constr cuboid is while
        walking, the allowance of the robot's own motion [m] (a copy; None: the paper's
        cuboids, ``motion_relative`` off or no motion known yet)."""
        m = self._motion
        return m.widening().copy() if m is not None and m.known else None

    @property
    def recovering(self) -> bool:
        """True from a detection until the gait resumes (or the stabiliser gave up)."""
        return self._mode is not Mode.WALKING

    def reset(self) -> None:
        """Start afresh after a terminal decision (an operator's call): walking, the list A
        emptied, the ground learnt again from the next sample (the tilt then is the ground)."""
        self._mode = Mode.WALKING
        self._attempts.stop()
        self.stable_list = self._attempts.walk.stable_list = self._new_list()
        self.ground.reset()
        self._sensors.facets = None
        self._tracker.reset()
        if self._tracking is not None:
            self._tracking.forget()
        r = self._recovery
        r.slip_legs = r.recent_slip = ()
        r.gave_up = None
        self.log.emit(max(self._sensors.t_joints, self._sensors.t_imu), "reset")

    def _new_list(self) -> StableList:
        cfg = self.config
        return StableList(self.index, self.points, cfg.radius, cfg.k, cfg.list_length,
                          self._rng, self._pools)

    def close(self) -> None:
        """Release the planner's OMPL objects and the log file."""
        self._attempts.close()
        self.log.close()

