"""`analyze` over many bags: a folder of bags in worker processes and on a local Dask cluster
give the same results, equal to analysing each bag alone."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from interaction_segmenter.cli import main

pytestmark = [pytest.mark.process, pytest.mark.slow]

SEEDS = (61, 62)


@pytest.fixture(scope="module")
def corpus(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("corpus")
    for seed in SEEDS:
        args = ["simulate", "--family", "assembly", "--seed", str(seed), "--style", "brisk"]
        assert main([*args, "--parts", "3", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def with_workers(corpus: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("workers")
    assert (
        main(["analyze", "--bag", str(corpus), "--out", str(out), "--workers", "2", "--no-plots"])
        == 0
    )
    return out


def test_a_folder_of_bags_gives_one_results_folder_each_and_a_summary(
    corpus: Path, with_workers: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rows = json.loads((with_workers / "summary.json").read_text())
    assert [row["name"] for row in rows] == [f"assembly_s{seed}" for seed in SEEDS]
    for row in rows:
        assert not row["error"] and row["frames"] > 0
        hand_tp, hand_fp, hand_fn = row["scores"]["hand"]  # labels beside the bags: scored
        assert hand_tp > 0 and hand_tp + hand_fn > 0 and hand_fp >= 0
    text = (with_workers / "summary.txt").read_text()
    assert "all labelled bags" in text
    # Each results folder equals analysing that bag on its own.
    name = corpus / f"assembly_s{SEEDS[0]}"
    single = tmp_path / "single"
    args = ["analyze", "--scene", f"{name}.scene.yaml", "--bag", str(name), "--out", str(single)]
    assert main([*args, "--no-plots"]) == 0
    batch = with_workers / name.name / "results.json"
    assert batch.read_bytes() == (single / "results.json").read_bytes()


# A child Python: the cluster's scheduler and Dask's offload thread would otherwise stay on
# in the test process, and a threaded process does not fork (common.forked).
_DASK_RUN = """
import sys
import distributed
from interaction_segmenter.cli import main

if __name__ == "__main__":
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        sys.exit(main([*sys.argv[1:], "--scheduler", cluster.scheduler_address]))
"""


def test_a_local_dask_cluster_gives_the_same_results_as_worker_processes(
    corpus: Path, with_workers: Path, tmp_path: Path
) -> None:
    import distributed  # noqa: F401 - pinned in requirements.txt (the "cluster" extra)

    out = tmp_path / "dask"
    script = tmp_path / "dask_run.py"
    script.write_text(_DASK_RUN)
    args = ["analyze", "--bag", str(corpus), "--out", str(out), "--no-plots"]
    run = subprocess.run(
        [sys.executable, str(script), *args], capture_output=True, text=True, timeout=600
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert json.loads((out / "summary.json").read_text()) == json.loads(
        (with_workers / "summary.json").read_text()
    )
    for seed in SEEDS:
        name = f"assembly_s{seed}"
        assert (out / name / "results.json").read_bytes() == (
            with_workers / name / "results.json"
        ).read_bytes()


def test_bags_and_labels_must_pair_up(corpus: Path, tmp_path: Path, capsys) -> None:
    name = corpus / f"assembly_s{SEEDS[0]}"
    args = ["analyze", "--bag", str(name), "--bag", str(corpus / f"assembly_s{SEEDS[1]}")]
    args += ["--labels", f"{name}.labels.json", "--out", str(tmp_path / "x")]
    assert main(args) == 2
    assert "2 bags but 1 --labels" in capsys.readouterr().err


def test_analyze_checks_labels_against_the_scene_and_the_bag(
    corpus: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    name = corpus / f"assembly_s{SEEDS[0]}"
    truth = json.loads(Path(f"{name}.labels.json").read_text())
    typo = {"a": "right_hand", "b": "handel", "intervals": [[1.0, 2.0]]}
    labels = tmp_path / "typo.json"
    labels.write_text(json.dumps({"phases": [*truth["phases"], typo]}))
    args = ["analyze", "--scene", f"{name}.scene.yaml", "--bag", str(name), "--no-plots"]
    # A name the scene does not have: an error with a suggestion, before any work.
    assert main([*args, "--labels", str(labels), "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "phases[" in err and "'handel' is no hand or body of the scene" in err
    assert "(did you mean 'handle'?)" in err
    # Known names that the scene does not pair (a hand with a hand): left out, with a warning.
    unpaired = {"a": "right_hand", "b": "left_hand", "intervals": [[1.0, 2.0]]}
    labels.write_text(json.dumps({"phases": [*truth["phases"], unpaired]}))
    assert main([*args, "--labels", str(labels), "--out", str(tmp_path / "a")]) == 0
    assert "not in the scene, ignored: right_hand – left_hand" in capsys.readouterr().err
    late = tmp_path / "late.json"
    late.write_text(
        json.dumps(
            {"phases": [{"a": "right_hand", "b": "base_plate", "intervals": [[1000.0, 1001.0]]}]}
        )
    )
    assert main([*args, "--labels", str(late), "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "outside the recording" in err and "Traceback" not in err


def test_labels_of_another_method_beside_a_bag_leave_it_unscored(
    corpus: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A folder like bags/, where a glove bag's NAME.labels.json holds the action segmenter's
    labels: that bag is analysed without scores (with a note), the others are scored."""
    import shutil

    folder = tmp_path / "mixed"
    folder.mkdir()
    for seed in SEEDS:
        name = f"assembly_s{seed}"
        shutil.copytree(corpus / name, folder / name)
        for suffix in (".scene.yaml", ".labels.json"):
            shutil.copy(corpus / f"{name}{suffix}", folder / f"{name}{suffix}")
    other = folder / f"assembly_s{SEEDS[1]}.labels.json"
    other.write_text(json.dumps({"times": [0.0, 0.1], "labels": ["idle", "grasp"]}))
    out = tmp_path / "out"
    assert main(["analyze", "--bag", str(folder), "--out", str(out), "--no-plots"]) == 0
    assert f"note: {other} holds no phase labels" in capsys.readouterr().err
    rows = {row["name"]: row for row in json.loads((out / "summary.json").read_text())}
    assert not any(row["error"] for row in rows.values())
    assert rows[f"assembly_s{SEEDS[0]}"]["scores"]
    assert not rows[f"assembly_s{SEEDS[1]}"]["scores"]
    # Malformed JSON beside a bag is still an error of that bag, not silently unscored.
    other.write_text("{not json")
    assert main(["analyze", "--bag", str(folder), "--out", str(tmp_path / "o2"), "--no-plots"]) == 2
    rows = json.loads((tmp_path / "o2" / "summary.json").read_text())
    assert [row["name"] for row in rows if row["error"]] == [f"assembly_s{SEEDS[1]}"]
