"""The closed loop: a learned controller (the node's `ControllerRuntime`, guards included) drives
the simulated compliant robot of `sim.closed_loop` through a grating task, against two fixed
controllers on the same task instances.

Sampling as on a robot: the physics at 1 kHz; the end-effector and object poses at 100 Hz and the
F/T reading (contact force in the end-effector frame, with noise and a bias) at 500 Hz go into
the runtime as the node passes them; the runtime updates at 100 Hz (the node's rate_hz) and its
setpoint (diagonal stiffness, target position, target wrench; all guarded) is held until the
next update. The controllers:

* ``learned``: the runtime as the node runs it (default limits of config/controller_node.yaml)
  with ``segment_clock`` on (`runtime.ControllerRuntime.clocked`);
* ``learned_tracker_only``: the same without it (the targets' segment from the tracker alone):
  the ablation of that layer;
* ``position``: stiff position control along the same path: the same runtime (reference path,
  SEDS reaches) with the stiffness clamps closed at k_max (1500 N/m, 60 Nm/rad), no force
  targets (the path on every axis) and the progress set from the clock (a replay, as a robot
  program runs; not tracked);
* ``impedance``: the same with one fixed impedance, the clamps closed at the safe stiffness
  (300 N/m, 20 Nm/rad).

Score (`score`): the grating window runs from the first to the last moment the normal force
reaches ``grate_min_n``; a run succeeds when, inside it, the normal force is in the band for at
least 90 % of the time, contact (normal force > 0.5 N) is never lost for more than 0.1 s, and
the distance grated (slid with at least ``grate_min_n``) is at least 80 % of the demonstrated
stroke distance (the reference path's travel along the grater in the contact segment), and the
tool is off the grater for the run's last second (the task went on to the bowl).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.control.guard import Limits
from interaction_segmenter.control.model_file import ControllerModel
from interaction_segmenter.control.runtime import ControllerRuntime, RuntimeOptions
from interaction_segmenter.sim.closed_loop import GratingTask, ImpedanceRobot

FloatArray = NDArray[np.float64]
CONTROLLERS = ("learned", "learned_tracker_only", "position", "impedance")
PHYSICS_HZ, POSE_HZ, WRENCH_HZ, UPDATE_HZ = 1000, 100, 500, 100
LEARNED = Limits((50.0, 5.0), (1500.0, 60.0), (2000.0, 100.0), (300.0, 20.0))
STIFF = Limits((1500.0, 60.0), (1500.0, 60.0), (2000.0, 100.0), (1500.0, 60.0))
FIXED = Limits((300.0, 20.0), (300.0, 20.0), (2000.0, 100.0), (300.0, 20.0))
LOST_N, MAX_LOSS_S, IN_BAND, GRATED_SHARE, LIFTED_S = 0.5, 0.1, 0.9, 0.8, 1.0
BAND = (0.5, 1.5)  # the normal-force band, times the demonstrations' pressing force
GRATE_MIN_N = 2.0  # below this the grater only rubs (sim.closed_loop.Contact's default)
NOMINAL_LENGTH_M = 0.10  # the vegetable of a demonstration with the mean contact height


@dataclass
class Run:
    times: FloatArray
    normal_force: FloatArray  # N
    grated: FloatArray  # m, cumulative
    segment: FloatArray  # the runtime's segment index
    wrench_norm: FloatArray  # the target force sent, N


@dataclass
class Outcome:
    success: bool
    grated_m: float
    peak_force_n: float
    in_band: float  # share of the grating window
    longest_loss_s: float
    window_s: float
    target_force_peak_n: float
    lifted: bool  # off the grater for the run's last LIFTED_S (the task went on)


def make_runtime(model: ControllerModel, controller: str) -> ControllerRuntime:
    if controller not in CONTROLLERS:
        raise ValueError(f"controller {controller!r}: one of {CONTROLLERS}")
    limits = {"position": STIFF, "impedance": FIXED}.get(controller, LEARNED)
    learned = controller.startswith("learned")
    options = RuntimeOptions(force_targets=learned, segment_clock=controller == "learned")
    return ControllerRuntime(model, limits, options=options)


def run_episode(
    model: ControllerModel,
    task: GratingTask,
    controller: str,
    seed: int = 0,
    duration_s: float | None = None,
) -> Run:
    runtime = make_runtime(model, controller)
    robot = ImpedanceRobot(task, damping_ratio=model.damping_ratio, rate_hz=PHYSICS_HZ)
    rng = np.random.default_rng(seed)
    bias = rng.normal(0.0, 0.3, 6) * np.array([1, 1, 1, 0.05, 0.05, 0.05])
    span = float(model.times[-1] - model.times[0])
    steps = round((duration_s or 1.5 * span) * PHYSICS_HZ)
    objects = {
        "grater": (task.grater_origin, task.grater_quaternion),
        "bowl": (task.bowl_origin, task.bowl_quaternion),
    }
    stiffness = runtime.limits.safe_stiffness
    target, wrench, segment = robot.state.position.copy(), np.zeros(6), 0
    log = np.zeros((steps, 5))
    for i in range(steps):
        t = i / PHYSICS_HZ
        if i % (PHYSICS_HZ // POSE_HZ) == 0:
            for name, (p, q) in objects.items():
                if name in runtime.objects:
                    runtime.on_object(name, t, p, q)
            runtime.on_end_effector(t, robot.state.position, task.ee_quaternion, t)
        if i % (PHYSICS_HZ // WRENCH_HZ) == 0:
            noise = rng.normal(0.0, 0.1, 6) * np.array([1, 1, 1, 0.05, 0.05, 0.05])
            runtime.on_wrench(t, robot.sensor_wrench() + bias + noise)
        if i % (PHYSICS_HZ // UPDATE_HZ) == 0:
            if not controller.startswith("learned"):
                # The fixed controllers replay the path on the clock (from the end of the bias
                # warm-up), as a robot program would: their progress is not tracked.
                clock = round((t - model.settings.bias_window_s) * model.settings.rate_hz)
                runtime.tracker.progress = int(np.clip(clock, 0, len(model.times) - 1))
            setpoint = runtime.update(t).setpoint
            stiffness = setpoint.stiffness
            wrench = setpoint.wrench
            if setpoint.target_position is not None:
                target = setpoint.target_position
            segment = setpoint.segment_index
        state = robot.step(stiffness, target, wrench)
        log[i] = (t, state.normal_force, state.grated, segment, np.linalg.norm(wrench[:3]))
    return Run(*(np.ascontiguousarray(log[:, k]) for k in range(5)))


def stroke_distance(model: ControllerModel) -> float:
    """The reference path's travel along the surface (x, y of its reference frame) inside the
    segments with a force axis: what the demonstrations grated."""
    path = model.reference_path
    if path is None:
        raise ValueError("the controller file has no reference path (learn it again)")
    total = 0.0
    for segment in model.segments:
        if "force" not in segment.modes.values():
            continue
        inside = (model.times >= segment.t_start) & (model.times <= segment.t_end)
        total += float(np.linalg.norm(np.diff(path[inside, :2], axis=0), axis=1).sum())
    return total


def score(run: Run, required_m: float, band: tuple[float, float], grate_min_n: float) -> Outcome:
    f = run.normal_force
    dt = float(run.times[1] - run.times[0])
    pressed = np.flatnonzero(f >= grate_min_n)
    if len(pressed) == 0:
        return Outcome(False, float(run.grated[-1]), float(f.max()), 0.0, 0.0, 0.0, 0.0, True)
    window = slice(pressed[0], pressed[-1] + 1)
    inside = f[window]
    in_band = float(np.mean((inside >= band[0]) & (inside <= band[1])))
    lost = inside < LOST_N
    longest, run_length = 0, 0
    for flag in lost:
        run_length = run_length + 1 if flag else 0
        longest = max(longest, run_length)
    grated = float(run.grated[-1])
    lifted = bool((f[run.times >= run.times[-1] - LIFTED_S] < LOST_N).all())
    success = (
        in_band >= IN_BAND
        and longest * dt <= MAX_LOSS_S
        and grated >= GRATED_SHARE * required_m
        and lifted
    )
    return Outcome(
        bool(success),
        grated,
        float(f.max()),
        in_band,
        longest * dt,
        len(inside) * dt,
        float(run.wrench_norm.max()),
        lifted,
    )
