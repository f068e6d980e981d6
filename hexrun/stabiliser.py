"""The stabiliser: what the robot's control loop calls on every sensor update.

Each call (:meth:`Stabiliser.on_joints`, :meth:`Stabiliser.on_imu`,
:meth:`Stabiliser.on_path_done`) returns a :class:`~hexrun.decision.Decision` and never
raises. Detection (paper, section 2.2) tests the latest joints with the IMU's tilt about the
learnt ground plane (:mod:`hexrun.detect.ground`) against M_constr; Algorithm 1 adds a set to the
list A for every new joint sample while the robot is stable; Algorithm 2 walks the
candidates (:mod:`hexrun.recovery.walk`), plans to one per call, hands out the path and
re-checks after it has been executed, until the state is inside M_constr again, or gives up
within bounded attempts and time (a terminal ``fault``). docs/runtime.md has the details.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import time

import numpy as np

from hexrun.artefact.cache import StableCache
from hexrun.artefact.compat import runtime_cloud
from hexrun.config import RuntimeConfig
from hexrun.decision import Decision as Decision
from hexrun.decision import Kind as Kind
from hexrun.detect.ground import GroundPlane
from hexrun.cycle import cycle_sample_dt
from hexrun.detect.tracker import CycleTracker
from hexrun.events import EventLog
from hexrun.geometry import quaternion_from_roll_pitch
from hexrun.model.constraints import ConstraintMap
from hexrun.model.support import SupportPredictor
from hexrun.recovery.deflection import compensated
from hexrun.recovery.effort import RecoveryEffort
from hexrun.recovery.ompl_planner import RecoveryPlanner
from hexrun.recovery.problem import build_recovery_problem
from hexrun.recovery.trajectory import densify, time_parameterise
from hexrun.recovery.walk import CandidateWalk
from hexrun.sensing import check_joints, check_quaternion, check_time
from hexrun.stable_list.pools import PhasePools
from hexrun.stable_list.populate import StableList

_Mode = enum.Enum("_Mode", "WALKING RECOVERING EXECUTING SETTLING GAVE_UP")


_JOINT_SLACK = 0.05  # [rad] beyond the URDF limits a reading is implausible
_FACETS_EVERY_S = 0.1  # [s] the ground estimate's facets are predicted this often at most


class Stabiliser:
    """Slip detection, the stable list (Algorithm 1) and recovery (Algorithm 2).

    Args:
        cache: the loaded artefact (:func:`hexrun.load`).
        config: run-time parameters (mode, r, k, list length, budget, speeds, seed, ...).
        log: event log (default: in memory only).
        constraints: the constraint map of the robot's config (``build_robot(config).cmap``);
            the artefact's constraints must match it (:mod:`hexrun.artefact.compat`). None: only the
            mode is checked.

    Raises:
        ConstraintMismatchError: the artefact was built for other constraints (and
            ``config.on_constraint_mismatch`` is "refuse").
        ArtefactValueError: no point of P is inside the runtime's M_stable.
    """

    def __init__(self, cache: StableCache, config: RuntimeConfig | None = None, *,
                 log: EventLog | None = None, constraints: ConstraintMap | None = None) -> None:
        self.cache = cache
        self.config = cfg = config or RuntimeConfig()
        cloud = runtime_cloud(cache, cfg, constraints)
        self.log = log or EventLog()
        self.cmap, self.points, self.index, self.notes = cloud
        self._rng = np.random.default_rng(cfg.seed)
        self._pools = PhasePools.configured(self.index, cache.cycle_q, cfg)
        self.stable_list = self._new_list()
        self._walk = CandidateWalk(self.stable_list, self.points, self.index, cache.model,
                                   self.cmap.constraints, cfg)
        self._check_step = cache.check_step
        # the margin is asked of the targets (P), not of every state on the way to one
        self._plan_cmap = self.cmap.with_margin(0.0)
        self._planner = RecoveryPlanner(self._plan_cmap, seed=cfg.seed,
                                        straight_line_first=cfg.straight_line_first,
                                        max_iterations=cfg.plan_iterations,
                                        shortcut_steps=cfg.shortcut_steps)
        self._tracker = CycleTracker(
            cache.model, cache.cycle_q, travel_limit=cfg.track_travel,
            speed_limit=cfg.track_speed, rate_samples=cfg.track_rate_samples,
            arm_samples=cfg.track_arm_samples, contact_tol=self.cmap.support.contact_tol,
            sample_dt=cycle_sample_dt(cache.cycle_time, cache.cycle_period))
        self.ground = GroundPlane(enabled=cfg.estimate_ground,
                                  time_constant=cfg.ground_time_constant,
                                  rate_limit=cfg.ground_rate_limit, max_tilt=cfg.ground_tilt_max)
        self._track_slip: tuple[int, ...] = ()  # legs of a tracking slip on this joint sample
        self._phase_index: int | None = None  # the tracker's cycle sample for this sample
        self._slip_legs: tuple[int, ...] = ()  # legs of the detection being recovered
        self._recent_slip: tuple[int, ...] = ()  # ... of the last recovery, until re-armed
        self._lower = np.asarray(cache.model.lower) - _JOINT_SLACK  # plausible readings
        self._upper = np.asarray(cache.model.upper) + _JOINT_SLACK
        self._q: np.ndarray | None = None
        self._tips: np.ndarray | None = None  # the foot tips of _q in B [m]
        self._facets: np.ndarray | None = None  # (m, 3) resting facets' normals in B ...
        self._t_facets = -math.inf  # ... of the joint sample taken then [s]
        self._ground_support = SupportPredictor(cache.model.n_legs, self.cmap.support.contact_tol)
        self._t_joints = -math.inf
        self._rp: tuple[float, float] | None = None
        self._t_imu = -math.inf
        self._new_joints = self._new_imu = False
        self._mode = _Mode.WALKING
        self._plan: Decision | None = None
        self._gave_up: Decision | None = None
        self._plan_id = 0
        self._t_done = math.nan
        self._effort = RecoveryEffort(cfg, self._plan_cmap, self._check_step)
        self._no_candidate = False

    # ------------------------------------------------------------------ sensor inputs
    def on_joints(self, t: float, q: object) -> Decision:
        """A joint-angle sample (nq,) [rad] taken at ``t`` [s]."""
        try:
            tf, why = check_time(t, self._t_joints)
            if why:
                return self._fault(tf, f"joints: {why}")
            reading = check_joints(q, self._lower, self._upper)
            if reading.reason:
                return self._fault(tf, f"joints: {reading.reason}")
            self._q, self._t_joints, self._new_joints = reading.value, tf, True  # type: ignore[assignment]
            self._tips = self.cache.model.tips_single(reading.value)  # (L, 3) in B [m]
            self._track(tf, reading.value)  # type: ignore[arg-type]
            return self._tick(tf)
        except Exception as exc:  # never into the control loop
            return self._fault(_finite_or_nan(t), f"internal error: {type(exc).__name__}: {exc}")

    def on_imu(self, t: float, quaternion: object) -> Decision:
        """An IMU orientation sample, quaternion (w, x, y, z) of B in a gravity-aligned frame."""
        try:
            tf, why = check_time(t, self._t_imu)
            if why:
                return self._fault(tf, f"IMU: {why}")
            reading = check_quaternion(quaternion)
            if reading.reason:
                return self._fault(tf, f"IMU: {reading.reason}")
            self._rp, self._t_imu, self._new_imu = reading.value, tf, True  # type: ignore[assignment]
            return self._tick(tf)
        except Exception as exc:
            return self._fault(_finite_or_nan(t), f"internal error: {type(exc).__name__}: {exc}")

    def on_imu_roll_pitch(self, t: float, roll: float, pitch: float) -> Decision:
        """An IMU sample given as roll and pitch [rad] (the convention of hexrun)."""
        try:
            r, p = _finite_or_nan(roll), _finite_or_nan(pitch)
            if math.isnan(r) or math.isnan(p):
                return self._fault(_finite_or_nan(t), f"IMU: roll {roll!r:.40} and pitch "
                                   f"{pitch!r:.40} must be finite numbers")
            return self.on_imu(t, quaternion_from_roll_pitch(r, p))
        except Exception as exc:
            return self._fault(_finite_or_nan(t), f"internal error: {type(exc).__name__}: {exc}")

    def on_path_done(self, t: float) -> Decision:
        """The executor finished the last ``recover`` path at ``t`` [s]; re-check next."""
        try:
            tf, why = check_time(t, -math.inf)
            if why:  # a NaN here would make every later sample look stale or fresh
                return self._fault(tf, f"path done: {why}")
            if self._mode is _Mode.EXECUTING:
                self._mode = _Mode.SETTLING
                self._t_done = tf
                self._effort.executed()
                self.log.emit(tf, "executed", plan_id=self._plan_id, paths=self._effort.paths)
            return self._tick(tf) if self._q is not None and self._rp is not None else \
                self._fault(tf, "waiting for sensors")
        except Exception as exc:
            return self._fault(_finite_or_nan(t), f"internal error: {type(exc).__name__}: {exc}")

    # ------------------------------------------------------------------ state machine
    def _tick(self, t: float) -> Decision:
        if self._q is None or self._rp is None:
            return self._fault(t, "waiting for " + ("joints" if self._q is None else "IMU"))
        if t - self._t_joints > self.config.joint_timeout:
            return self._fault(t, f"joints stale ({t - self._t_joints:.3f} s old)")
        if t - self._t_imu > self.config.imu_timeout:
            return self._fault(t, f"IMU stale ({t - self._t_imu:.3f} s old)")
        if self._mode is _Mode.GAVE_UP:
            return dataclasses.replace(self._gave_up, t=t)  # type: ignore[type-var]
        if self._mode is _Mode.EXECUTING:
            if t - self._effort.t_detect < self.config.recovery_max_time:
                return self._plan  # type: ignore[return-value]
            return self._give_up(t, f"no recovery within {self.config.recovery_max_time:g} s "
                                 "of the detection (the last path was not reported done)")
        q = self._q
        if self._mode is _Mode.WALKING and not self.ground.known:
            self._learn_ground(q)  # the first sample: the robot stands on the ground
        roll, pitch = self.ground.about_ground(*self._rp)  # B about L
        inside = self.cmap.contains_measured(q, roll, pitch, tips_in_body=self._tips)
        if self._mode is _Mode.WALKING:
            if inside and not self._track_slip:
                self._learn_ground(q)
                if self._new_joints:
                    self.stable_list.populate(q, self._phase_index)
                    self._new_joints = False
                return Decision(Kind.CONTINUE, t)
            self._detect(t, q, roll, pitch)
        elif self._mode is _Mode.SETTLING:
            if self._t_joints <= self._t_done or self._t_imu <= self._t_done:
                return Decision(Kind.HOLD, t, reason="waiting for sensors after the path")
            if inside:
                return self._resume(t, q)
            v = self.cmap.constraints.violation(self.cmap.measured(q, roll, pitch), inner=False)
            off = self._effort.still_critical(q, roll, pitch)
            self.log.emit(t, "still_critical", attempts=self._effort.attempts,
                          legs=[self.cache.model.leg_names[i] for i in np.flatnonzero(v.tips[0])],
                          tip_violation_m=v.tips[0], angle_violation_rad=v.angles[0],
                          unexplained_roll=off[0], unexplained_pitch=off[1])
            self._mode = _Mode.RECOVERING
        elif inside:  # RECOVERING and the state came back by itself
            return self._resume(t, q)
        why = self._effort.exhausted(t)
        return self._give_up(t, why) if why else self._attempt(t, q, roll, pitch)

    def _learn_ground(self, q: np.ndarray) -> None:
        """Feed a new IMU sample, with the resting facets of a joint sample at most
        ``_FACETS_EVERY_S`` older, to the ground estimate (only while stable, and at the
        very start). The facets need no margins: a predictor without them, at ~10 Hz."""
        if not (self.ground.enabled and self._new_imu):
            return
        if self._facets is None or self._t_joints - self._t_facets >= _FACETS_EVERY_S:
            tips, com = self.cache.model.tips_and_com(q[None])
            self._facets = self._ground_support.predict(tips, com).facet_normal
            self._t_facets = self._t_joints
        self.ground.learn(self._t_imu, *self._rp, self._facets)  # type: ignore[misc]
        self._new_imu = False

    def _track(self, t: float, q: np.ndarray) -> None:
        """Run the cycle tracker on a new joint sample while walking (reset otherwise)."""
        self._track_slip = ()
        self._phase_index = None
        if self._mode is not _Mode.WALKING:
            self._tracker.reset()
        elif self.config.track_detection and self.cmap.constraints.mode != "orientation":
            verdict = self._tracker.update(t, q, self._tips)
            self._phase_index = verdict.phase_index
            self._track_slip = verdict.legs if verdict.slipping else ()
            if verdict.armed:  # back on the cycle: the last recovery is over
                self._recent_slip = ()

    def _detect(self, t: float, q: np.ndarray, roll: float, pitch: float) -> None:
        state = self.cmap.measured(q, roll, pitch)
        v_all = self.cmap.constraints.violation(state, inner=False)
        v = v_all.masked(self.cmap.constraints.mode)
        outside = [int(i) for i in np.flatnonzero(v.tips[0] > 0)]
        angles = [n for n, e in zip(("roll", "pitch"), v.angles[0], strict=True) if e > 0]
        names = self.cache.model.leg_names
        by = ("constraints", "tracking") if (outside or angles) and self._track_slip else \
            ("tracking",) if self._track_slip else ("constraints",)
        ground = self.ground.ground_roll_pitch()
        self.log.emit(t, "detected", legs=[names[i] for i in outside], angles=angles,
                      tracking_legs=[names[i] for i in self._track_slip], by=list(by),
                      roll=roll, pitch=pitch, tip_violation_m=v_all.tips[0],
                      angle_violation_rad=v_all.angles[0], sets_in_list=len(self.stable_list),
                      ground_roll=ground[0], ground_pitch=ground[1])
        tips = v_all.tips[0]  # the slipped legs, whatever the mode constrains
        new = self._track_slip or tuple(int(i) for i in np.argsort(-tips) if tips[i] > 0)
        # a detection before the robot is back on its cycle continues the last recovery
        self._slip_legs = self._recent_slip + tuple(i for i in new if i not in self._recent_slip)
        self._track_slip = ()
        self._mode = _Mode.RECOVERING
        self._effort.start(t)
        self._no_candidate = False
        self._walk.start(self._slip_legs)

    def _attempt(self, t: float, q: np.ndarray, roll: float, pitch: float) -> Decision:
        candidate = self._walk.next(t, q, self.log)
        if candidate is None:
            reason = (f"no candidate: the list is empty and P has no point within "
                      f"{8 * self.config.radius:g} rad of c_current")
            if not self._no_candidate:  # once per detection, not on every call
                self.log.emit(t, "no_candidate", message=reason)
                self._no_candidate = True
            return Decision(Kind.HOLD, t, reason=reason)
        self._no_candidate = False
        effort = self._effort
        t0 = time.perf_counter()
        fields: dict[str, object] = {"attempt": effort.attempts + 1,
                                     "set_age": candidate.set_age,
                                     "member": candidate.member,
                                     "from_cloud": candidate.from_cloud}
        try:  # a failing attempt, whatever failed, is a hold: the next call tries the next
            problem = build_recovery_problem(self._plan_cmap, q, roll, pitch, candidate.q,
                                             check_step=self._check_step)
            effort.attempt(problem.orientation_offset)
            result = self._planner.plan(problem, self.config.plan_budget)
            fields.update(status=result.status, plan_time_s=result.plan_time,
                          states_checked=result.states_checked, iterations=result.iterations,
                          capped=result.capped)
            if result.status != "solved" or result.path is None:
                self.log.emit(t, "attempt", **fields, message=result.message)
                return Decision(Kind.HOLD, t, reason=f"attempt {effort.attempts}: "
                                f"{result.status}")
            path = densify(self.cache.model, result.path, self.config.path_tip_step)
            times = time_parameterise(path, self.config.joint_speed)
            command = compensated(self.cache.model, self.cmap.support, path,
                                  self.config.servo_stiffness) \
                if self.config.servo_stiffness > 0 else None
        except Exception as exc:
            if effort.attempts < fields["attempt"]:  # type: ignore[operator]
                effort.attempt(np.zeros(2))  # the problem could not be built
            fields.update(status="error", plan_time_s=time.perf_counter() - t0)
            self.log.emit(t, "attempt", **fields, message=f"{type(exc).__name__}: {exc}")
            return Decision(Kind.HOLD, t, reason=f"attempt {effort.attempts}: error")
        effort.planned()
        self._plan_id += 1
        self.log.emit(t, "attempt", **fields, path_states=len(path),
                      path_length_rad=float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()),
                      duration_s=float(times[-1]), call_time_s=time.perf_counter() - t0)
        self._plan = Decision(Kind.RECOVER, t, path=path, times=times, command=command,
                              plan_id=self._plan_id, reason=f"attempt {effort.attempts}")
        self._mode = _Mode.EXECUTING
        return self._plan

    def _give_up(self, t: float, why: str) -> Decision:
        """The terminal decision: hold the pose with a fault until :meth:`reset`."""
        e = self._effort
        reason = e.reason(t, why)
        self.log.emit(t, "gave_up", reason=reason, attempts=e.attempts, executed_paths=e.paths,
                      t_detect=e.t_detect, unexplained_roll=e.offset[0],
                      unexplained_pitch=e.offset[1])
        self._mode = _Mode.GAVE_UP
        self._walk.stop()
        self._gave_up = Decision(Kind.FAULT, t, reason=reason, t_detect=e.t_detect,
                                 planning_calls=e.attempts, executed_paths=e.paths,
                                 terminal=True)
        return self._gave_up

    def _resume(self, t: float, q: np.ndarray) -> Decision:
        """Back inside M_constr: the gait resumes at the slipped leg's lift-off (resume_phase
        "step_out", when the legs of the detection are known and lift off in the cycle) or
        at the cycle sample nearest c_current."""
        how = self.config.resume_phase
        idx = self._tracker.lift_off_index(self._slip_legs) if how == "step_out" else None
        if idx is None:
            d = np.linalg.norm(self.cache.cycle_q - q, axis=1)
            idx, how = int(np.argmin(d)), "nearest"
        phase = float(self.cache.cycle_phase[idx])
        e = self._effort
        t_rec = t - e.t_detect
        self._recent_slip, self._slip_legs = self._slip_legs, ()
        self.log.emit(t, "resumed", t_rec_s=t_rec, attempts=e.attempts,
                      executed_paths=e.paths, phase=phase, phase_from=how)
        self._mode = _Mode.WALKING
        self._walk.stop()
        self._tracker.reset(idx, t + self.config.resume_blend)  # the gait goes on there
        self._new_joints = False
        return Decision(Kind.RESUME, t, phase=phase, reason=f"t_rec {t_rec:.3f} s",
                        t_detect=e.t_detect, planning_calls=e.attempts, executed_paths=e.paths)

    def _fault(self, t: float, reason: str) -> Decision:
        self.log.emit(t if math.isfinite(t) else math.nan, "fault", reason=reason)
        return Decision(Kind.FAULT, t, reason=reason)

    # ------------------------------------------------------------------ housekeeping
    @property
    def recovering(self) -> bool:
        """True from a detection until the gait resumes (or the stabiliser gave up)."""
        return self._mode is not _Mode.WALKING

    def reset(self) -> None:
        """Start afresh after a terminal decision (an operator's call): walking, the list A
        emptied, the ground learnt again from the next sample (the tilt then is the ground)."""
        self._mode = _Mode.WALKING
        self._walk.stop()
        self.stable_list = self._walk.stable_list = self._new_list()
        self.ground.reset()
        self._facets = None
        self._tracker.reset()
        self._slip_legs = self._recent_slip = self._track_slip = ()
        self._gave_up = None
        self.log.emit(max(self._t_joints, self._t_imu), "reset")

    def _new_list(self) -> StableList:
        cfg = self.config
        return StableList(self.index, self.points, cfg.radius, cfg.k, cfg.list_length,
                          self._rng, self._pools)

    def close(self) -> None:
        """Release the planner's OMPL objects and the log file."""
        self._planner.close()
        self.log.close()


def _finite_or_nan(t: object) -> float:
    try:
        tf = float(t)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan
    return tf if math.isfinite(tf) else math.nan

