"""Labels between ELAN / CSV and the suite's JSON: an .eaf written by pympi (as a lab's ELAN
session leaves it) goes to labels and back with every annotation kept, checked with another
parser (xml.etree); CSV round trips are exact; bad files are one-line errors."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from pympi import Elan

from interaction_segmenter.cli import main
from interaction_segmenter.common import paths
from interaction_segmenter.common.errors import FileFormatError
from interaction_segmenter.io.label_exchange import MAX_VALUE_CHARS, read_annotations
from interaction_segmenter.io.labels import load_results


def _etree_annotations(path: Path) -> set[tuple[str, int, int, str]]:
    """(tier, start ms, end ms, value) of every alignable annotation, read with xml.etree."""
    root = ET.parse(path).getroot()
    slots = {s.get("TIME_SLOT_ID"): int(s.get("TIME_VALUE", "-1")) for s in root.iter("TIME_SLOT")}
    found = set()
    for tier in root.iter("TIER"):
        for a in tier.iter("ALIGNABLE_ANNOTATION"):
            value = a.findtext("ANNOTATION_VALUE") or ""
            found.add(
                (tier.get("TIER_ID"), slots[a.get("TIME_SLOT_REF1")],
                 slots[a.get("TIME_SLOT_REF2")], value)
            )  # fmt: skip
    return found


def _tier_ids(path: Path) -> list[str]:
    return [t.get("TIER_ID", "") for t in ET.parse(path).getroot().iter("TIER")]


def _lab_eaf(path: Path) -> None:
    """An ELAN file as a lab writes it with pympi: phase tiers (one empty) and an actions tier."""
    eaf = Elan.Eaf(author="a lab")
    eaf.add_linked_file("take.mp4", mimetype="video/mp4")
    eaf.remove_tier("default")
    for tier in ("right_hand – cup", "right_hand – knife", "left_hand – cup", "actions"):
        eaf.add_tier(tier)
    eaf.add_annotation("right_hand – cup", 1250, 3999, "phase")
    eaf.add_annotation("right_hand – cup", 7001, 9000, "phase")
    eaf.add_annotation("left_hand – cup", 0, 12345, "phase")
    eaf.add_annotation("actions", 500, 2500, "reach")
    eaf.add_annotation("actions", 2500, 6000, "pour")
    eaf.add_annotation("actions", 6001, 9999, "place back")
    eaf.to_file(str(path))


def test_elan_round_trip_keeps_every_annotation(tmp_path: Path) -> None:
    source = tmp_path / "lab.eaf"
    _lab_eaf(source)
    truth = _etree_annotations(source)
    phases_json, actions_json = tmp_path / "phases.json", tmp_path / "actions.json"
    assert main(["labels", str(source), "--out", str(phases_json), "--kind", "phases"]) == 2
    # The actions tier is not a pair: phases need their own file; split it with --tier.
    phase_only = tmp_path / "phase_only.eaf"
    eaf = Elan.Eaf(str(source))
    eaf.remove_tier("actions")
    eaf.to_file(str(phase_only))
    assert main(["labels", str(phase_only), "--out", str(phases_json)]) == 0
    results = load_results(phases_json)  # the suite's own reader takes it
    pairs = {(p.a, p.b): p.intervals for p in results.phases}
    assert pairs[("right_hand", "knife")] == []  # the empty tier: labelled, never interacting
    assert pairs[("right_hand", "cup")] == [(1.25, 3.999), (7.001, 9.0)]
    assert main(["labels", str(source), "--out", str(actions_json), "--tier", "actions"]) == 0
    segments = json.loads(actions_json.read_text())["segments"]
    assert [s["label"] for s in segments] == ["reach", "pour", "place back"]

    back_phases, back_actions = tmp_path / "phases.eaf", tmp_path / "actions.eaf"
    assert main(["labels", str(phases_json), "--out", str(back_phases)]) == 0
    assert main(["labels", str(actions_json), "--out", str(back_actions)]) == 0
    assert _etree_annotations(back_phases) | _etree_annotations(back_actions) == truth
    assert set(_tier_ids(back_phases)) | set(_tier_ids(back_actions)) == set(_tier_ids(source))
    # ELAN itself reads it back (pympi, the library ELAN users script with).
    assert Elan.Eaf(str(back_actions)).get_annotation_data_for_tier("actions")[2][2] == "place back"


def test_offset_puts_elan_times_on_the_bag_clock(tmp_path: Path) -> None:
    source = tmp_path / "lab.eaf"
    _lab_eaf(source)
    tiers = read_annotations(source, offset_s=1000.0)
    assert tiers["actions"][0].t_start == pytest.approx(1000.5)
    out = tmp_path / "actions.json"
    args = ["labels", str(source), "--tier", "actions", "--offset", "1000", "--out", str(out)]
    assert main(args) == 0
    back = tmp_path / "back.eaf"
    assert main(["labels", str(out), "--offset", "1000", "--out", str(back)]) == 0
    assert _etree_annotations(back) == {a for a in _etree_annotations(source) if a[0] == "actions"}


@pytest.mark.parametrize(
    "labels", ["assembly_demo.labels.json", "glove_s1.labels.json", "glove_long.labels.json"]
)
def test_csv_round_trip_is_exact(tmp_path: Path, labels: str) -> None:
    original = paths.bags_dir() / labels
    csv_path, back = tmp_path / "labels.csv", tmp_path / "back.json"
    assert main(["labels", str(original), "--out", str(csv_path)]) == 0
    assert main(["labels", str(csv_path), "--out", str(back)]) == 0
    again = tmp_path / "again.csv"
    assert main(["labels", str(back), "--out", str(again)]) == 0
    assert again.read_text() == csv_path.read_text()
    data = json.loads(original.read_text())
    if "phases" in data:
        phases = {(p["a"], p["b"]): p["intervals"] for p in json.loads(back.read_text())["phases"]}
        assert phases == {(p["a"], p["b"]): p["intervals"] for p in data["phases"]}


def test_controller_segments_to_elan_and_back(tmp_path: Path) -> None:
    data = {
        "demos": {
            "bags/demo0": {
                "segments": [
                    {"t_start": 0.0, "t_end": 3.06, "reference": "grater",
                     "axes": {"x": "P", "y": "P", "z": "F"},
                     "stiffness": {"x": 1039.0, "y": 1038.5, "z": 524.0}},
                ]
            }
        }
    }  # fmt: skip
    source = tmp_path / "segments.json"
    source.write_text(json.dumps(data))
    eaf, back = tmp_path / "segments.eaf", tmp_path / "back.json"
    assert main(["labels", str(source), "--out", str(eaf)]) == 0
    assert main(["labels", str(eaf), "--out", str(back)]) == 0
    assert json.loads(back.read_text()) == data


def test_bad_label_files_are_one_line_errors(tmp_path: Path, capsys) -> None:
    big = tmp_path / "big.csv"
    big.write_text("tier,t_start,t_end,label\nactions,0,1," + "x" * 10_000_000 + "\n")
    with pytest.raises(FileFormatError, match="field larger than field limit"):
        read_annotations(big)
    big.write_text("tier,t_start,t_end,label\nactions,0,1," + "x" * 100_000 + "\n")
    with pytest.raises(FileFormatError, match=f"at most {MAX_VALUE_CHARS}"):
        read_annotations(big)
    bad = tmp_path / "bad.csv"
    bad.write_text("tier,t_start,t_end,label\nactions,2,1,reach\n")
    with pytest.raises(FileFormatError, match=r"line 2: times 2\.0, 1\.0"):
        read_annotations(bad)
    bad.write_text("tier,t_start,t_end,label\nactions,nan,1,reach\n")
    with pytest.raises(FileFormatError, match="finite"):
        read_annotations(bad)
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    assert main(["labels", str(deep), "--out", str(tmp_path / "x.eaf")]) == 2
    assert "nested too deeply" in capsys.readouterr().err
    not_xml = tmp_path / "x.eaf"
    not_xml.write_text("<ANNOTATION_DOCUMENT")
    with pytest.raises(FileFormatError, match="not an ELAN file"):
        read_annotations(not_xml)
