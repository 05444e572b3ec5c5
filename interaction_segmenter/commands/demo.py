"""`make demo`: the shipped assembly bag through the live node suite.

Starts `interaction-segmenter run` (the interaction node in its own process) and
`interaction-segmenter replay <demo bag>` on a localhost-only DDS graph, records what the
node publishes, and then prints the detected hand-object and object-object phases, the
constraints and the assembly order, scores them against the bag's ground truth and writes
results.json, phases.png and assembly.png into `demo_out/`.

Before the scores it prints what the node accepted of the samples the replay sent, the frames
it computed and shed, and its health (last and worst report). When input was lost (below 99 %
accepted or computed, or a reset) the scores are marked NOT REPRESENTATIVE with the reason.
The rate: real time (1x, what a tracker delivers) unless `--rate` is given; a run at the
default rate that could not keep up is repeated once at the rate the node sustained
(`phases.live_results.sustainable_rate`), and if that fails too the demo says so.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from interaction_segmenter.common import paths
from interaction_segmenter.phases.live_results import RunVerdict
from interaction_segmenter.phases.recorder import PhaseRecorder
from interaction_segmenter.ros.graph import BackgroundSpinner, isolated_env, joined_context

DEMO_BAG = "assembly_demo"
DEFAULT_RATE = 1.0
MIN_RETRY_RATE = 0.5  # slower, the 73 s bag takes minutes: the demo says why instead


def demo_bag() -> Path:
    return paths.bags_dir() / DEMO_BAG


def record_live_run(
    bag: Path,
    scene: Path,
    rate: float,
    env: dict[str, str],
    params_file: Path | None = None,
    timeout_s: float = 600.0,
) -> PhaseRecorder:
    """Replay `bag` into the node suite; return the PhaseRecorder holding what it published.

    The suite (`interaction-segmenter run --scene`) and the replay run as separate processes,
    and the replay starts only once the recorder is matched with the node's outputs: a node
    publishes its first phases about a second after the first poses, and a recorder that is
    still discovering the node then would miss them. After the replay the recorder waits
    until the node's output has drained and a /diagnostics report from after the end has
    arrived, then stops the suite with SIGINT (as Ctrl-C would).
    """
    suite = [sys.executable, "-m", "interaction_segmenter.cli", "run", "--scene", str(scene)]
    if params_file is not None:
        suite += ["--params-file", str(params_file)]
    replay = [sys.executable, "-m", "interaction_segmenter.cli", "replay", str(bag)]
    replay += ["--rate", repr(rate), "--wait-for-subscribers", "30"]
    replay += ["--wait-topics", *_scene_topics(scene)]
    context = joined_context(env)  # the children's (possibly isolated) graph
    recorder = PhaseRecorder("live_run_recorder", context=context)
    spinner = BackgroundSpinner(recorder, context)
    deadline = time.monotonic() + timeout_s
    nodes = subprocess.Popen(suite, env=env)
    try:
        _wait_until(lambda: recorder.matched() or nodes.poll() is not None, deadline)
        if nodes.poll() is not None:
            raise RuntimeError(f"the node suite exited with code {nodes.returncode}")
        code = subprocess.call(replay, env=env, timeout=max(1.0, deadline - time.monotonic()))
        if code != 0:
            raise RuntimeError(f"the replay exited with code {code}")
        replay_done = time.monotonic()
        _wait_until(lambda: recorder.quiet_since(DRAIN_S), deadline)
        _wait_until(lambda: recorder.health_received_after(replay_done + DRAIN_S), deadline)
    finally:
        if nodes.poll() is None:
            nodes.send_signal(signal.SIGINT)
        try:
            code = nodes.wait(timeout=30)
        except subprocess.TimeoutExpired:
            nodes.kill()
            code = nodes.wait()
        spinner.stop()
        context.try_shutdown()
    if code != 0:
        raise RuntimeError(f"the node suite exited with code {code}")
    return recorder


DRAIN_S = 0.5  # no node output for this long after the replay: everything has arrived


def _wait_until(condition: Callable[[], bool], deadline: float) -> None:
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError("the live run did not finish in time")
        time.sleep(0.02)


def _scene_topics(scene: Path) -> list[str]:
    from interaction_segmenter.commands.run import scene_topics
    from interaction_segmenter.io.scene import load_scene

    return scene_topics(load_scene(scene))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="make demo", description=__doc__.splitlines()[0])
    parser.add_argument("--bag", type=Path, default=demo_bag())
    parser.add_argument(
        "--rate",
        type=float,
        default=None,
        help=f"replay speed factor (default {DEFAULT_RATE:g}; then a run that loses input is "
        "repeated once at the rate the node sustained)",
    )
    parser.add_argument("--out", type=Path, default=Path("demo_out"))
    args = parser.parse_args(argv)

    from interaction_segmenter.io.labels import load_results, results_metadata, save_results
    from interaction_segmenter.io.scene import load_scene
    from interaction_segmenter.phases.live_results import (
        decode_phase_arrays,
        live_results,
        run_verdict,
        sustainable_rate,
    )
    from interaction_segmenter.phases.plots import plot_run
    from interaction_segmenter.phases.reporting import evaluation_report, results_table

    bag: Path = args.bag
    scene_path, labels_path = bag_companions(bag)
    scene = load_scene(scene_path)
    env, note = isolated_env(dict(os.environ))
    sent = pose_samples_in(bag, scene_path)
    rate = DEFAULT_RATE if args.rate is None else args.rate
    while True:
        print(f"make demo: replaying {bag.name} at {rate:g}x through the live interaction node")
        print(f"make demo: {note}")
        started = time.monotonic()
        recorder = record_live_run(bag, scene_path, rate, env)
        verdict = run_verdict(recorder.health, sent)
        retry = sustainable_rate(rate, verdict)
        if verdict.representative or args.rate is not None or retry >= rate:
            break
        if retry < MIN_RETRY_RATE:
            print(
                f"\nmake demo: at {rate:g}x {'; '.join(verdict.reasons)}: the node would need a "
                f"rate of about {retry:g}x here; this machine is too busy for a demo below "
                f"{MIN_RETRY_RATE:g}x, so it is not run again\n"
            )
            break
        print(
            f"\nmake demo: at {rate:g}x {'; '.join(verdict.reasons)}: this machine is too busy "
            f"for that rate; running again at {retry:g}x\n"
        )
        rate = retry
    phases = decode_phase_arrays(recorder.phases)
    if not len(phases.times):
        print(node_health(recorder, verdict))
        print("make demo: the node published no phases: nothing to score", file=sys.stderr)
        return 1
    hands = decode_phase_arrays(recorder.hand_phases)
    results = live_results(phases, hands, recorder.constraints)
    print(
        f"\nmake demo: received {len(phases.frame_indices)} frames of phases and "
        f"{len(recorder.constraints)} constraint updates in {time.monotonic() - started:.1f} s\n"
    )
    print(node_health(recorder, verdict))
    if not verdict.representative:
        print(
            f"make demo: the scores below are NOT REPRESENTATIVE of the method: at {rate:g}x "
            + "; ".join(verdict.reasons)
            + f". Try --rate {sustainable_rate(rate, verdict):g} on a quieter machine.\n"
        )
    t0 = float(phases.times[0])
    results.metadata = results_metadata(t0, bag=bag.name, scene=scene_path.name, source="live")
    print(results_table(results, scene, t0))
    labels = load_results(labels_path) if labels_path.is_file() else None
    if labels is not None:
        print()
        print(evaluation_report(results, labels, scene, (phases.times[0], phases.times[-1])))
    print()
    print(detection_latency_table([raw for _, raw in recorder.transitions]))
    args.out.mkdir(parents=True, exist_ok=True)
    save_results(results, args.out / "results.json")
    written = plot_run(
        args.out, scene, phases.times, phases.pairs, phases.probabilities, results, labels
    )
    print("\nmake demo: wrote " + ", ".join(str(p) for p in [args.out / "results.json", *written]))
    return 0


def detection_latency_table(transitions: list[bytes]) -> str:
    """Detection latency (publication - dated time) of the node's transition events, per kind:
    what the timing scores above do not show (they compare dated times)."""
    import numpy as np

    from interaction_segmenter.phases.live_results import decode_transitions

    by_kind: dict[tuple[str, str], list[float]] = {}
    names = {0: "finger-object", 1: "object-object", 2: "hand-object"}
    for event in decode_transitions(transitions):
        speed = "confirmed" if event.confirmed else "provisional"
        by_kind.setdefault((names[event.kind], speed), []).append(event.latency_s)
    lines = ["== detection latency (s): publication - dated time, per transition event"]
    lines.append(f"{'pairs':15s} {'events':12s} {'n':>5s} {'median':>7s} {'p95':>7s}")
    for (kind, speed), values in sorted(by_kind.items()):
        latency = np.asarray(values)
        lines.append(
            f"{kind:15s} {speed:12s} {latency.size:5d} {np.median(latency):7.2f} "
            f"{np.percentile(latency, 95):7.2f}"
        )
    if len(lines) == 2:
        lines.append("(no transition event received)")
    return "\n".join(lines)


def node_health(recorder: PhaseRecorder, verdict: RunVerdict) -> str:
    """What the node took in and said, from its /diagnostics reports."""
    health = recorder.health
    if not health:
        return "node health: no /diagnostics report received\n"
    share = 100 * verdict.accepted / verdict.sent if verdict.sent else 100.0
    lines = [
        f"node input: accepted {verdict.accepted} of {verdict.sent} pose samples sent "
        f"({share:.1f} %); lost in transport {health.get('samples_lost_in_transport', '?')}, "
        f"frames computed {verdict.frames}, shed {verdict.frames_shed}",
        f"node health: last {recorder.health_level}: {recorder.health_message}; worst during "
        f"the run {recorder.worst_level or '?'}, first said: {recorder.worst_message or '-'}",
    ]
    keys = ["samples_invalid", "samples_out_of_order", "samples_late", "time_jumps"]
    keys += ["latency_ms_p50", "latency_ms_p99", "processing_ms_mean"]
    lines.append("node counts: " + ", ".join(f"{k} {health[k]}" for k in keys if k in health))
    return "\n".join(lines) + "\n"


def pose_samples_in(bag: Path, scene: Path) -> int:
    """How many messages the replay publishes on the node's pose topics."""
    from interaction_segmenter.io.bag_source import opened_selection

    with opened_selection(bag, _scene_topics(scene)) as selection:
        return selection.info.message_count


def bag_companions(bag: Path) -> tuple[Path, Path]:
    """The scene and ground-truth files shipped next to a bag (`NAME.scene.yaml`, ...)."""
    return bag.with_name(f"{bag.name}.scene.yaml"), bag.with_name(f"{bag.name}.labels.json")


if __name__ == "__main__":
    sys.exit(main())
