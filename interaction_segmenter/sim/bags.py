"""Bags, scenes and ground truth of the simulated demonstration families.

``write_assembly(sim, out_dir, name) -> DemonstrationFiles``
``write_kinesthetic(sim, out_dir, name) -> list[DemonstrationFiles]`` (one bag per demonstration)
``write_glove(sim, out_dir, name) -> DemonstrationFiles``
    A simulated demonstration as ``out_dir/<name>/`` (the bag, `io.bag_writer.write_bag`),
    ``out_dir/<name>.scene.yaml`` and its ground truth: ``<name>.labels.json`` (assembly: the
    labels format of `io.labels`, finger phases included with ``a`` = the finger) or
    ``<name>.truth.json`` (kinesthetic, glove: formats in `sim.kinesthetic` / `sim.glove`); glove
    also ``<name>.labels.json``, the glove labels format (`{"times": [...], "labels": [...]}`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from interaction_segmenter.io.bag_writer import write_bag
from interaction_segmenter.io.labels import save_results
from interaction_segmenter.io.scene import save_scene
from interaction_segmenter.sim.assembly import SimulatedAssembly
from interaction_segmenter.sim.glove import SimulatedGlove
from interaction_segmenter.sim.kinesthetic import SimulatedKinesthetic


@dataclass(frozen=True)
class DemonstrationFiles:
    bag: Path
    scene: Path
    truth: Path


def _prepare(out_dir: str | Path, name: str) -> tuple[Path, Path]:
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    return folder / name, folder / f"{name}.scene.yaml"


def write_assembly(sim: SimulatedAssembly, out_dir: str | Path, name: str) -> DemonstrationFiles:
    bag, scene_path = _prepare(out_dir, name)
    write_bag(bag, sim.scene, sim.samples, seed=sim.seed, overwrite=True)
    save_scene(sim.scene, scene_path)
    labels = Path(out_dir) / f"{name}.labels.json"
    save_results(sim.labels, labels)
    return DemonstrationFiles(bag, scene_path, labels)


def _save_json(data: dict[str, Any], path: Path) -> None:
    path.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def write_kinesthetic(
    sim: SimulatedKinesthetic, out_dir: str | Path, name: str
) -> list[DemonstrationFiles]:
    files = []
    for index, demonstration in enumerate(sim.demonstrations):
        demo_name = f"{name}_demo{index}"
        bag, scene_path = _prepare(out_dir, demo_name)
        write_bag(
            bag,
            sim.scene,
            demonstration.samples,
            demonstration.streams,
            seed=sim.seed * 100 + index,
            overwrite=True,
        )
        save_scene(sim.scene, scene_path)
        truth = Path(out_dir) / f"{demo_name}.truth.json"
        _save_json(demonstration.truth_dict(), truth)
        files.append(DemonstrationFiles(bag, scene_path, truth))
    return files


def write_glove(sim: SimulatedGlove, out_dir: str | Path, name: str) -> DemonstrationFiles:
    bag, scene_path = _prepare(out_dir, name)
    write_bag(bag, sim.scene, sim.samples, sim.streams, seed=sim.seed, overwrite=True)
    save_scene(sim.scene, scene_path)
    truth = Path(out_dir) / f"{name}.truth.json"
    _save_json(sim.truth_dict(), truth)
    # The same truth in the glove labels format of `train-clm` / `segment` (`actions.files`).
    stamps = sim.streams[sim.scene.joint_state_topic or ""].stamps
    labels = {"times": stamps.tolist(), "labels": [x or "empty" for x in sim.frame_labels]}
    _save_json(labels, Path(out_dir) / f"{name}.labels.json")
    return DemonstrationFiles(bag, scene_path, truth)
