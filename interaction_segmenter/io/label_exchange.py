"""Labels in and out: ELAN (.eaf) and CSV to the suite's JSON label files and back.

API
---
``read_annotations(path, offset_s=0.0) -> Tiers`` / ``write_annotations(path, tiers,
offset_s=0.0)``
    ELAN or CSV by the file's suffix. ELAN keeps integer milliseconds relative to its media;
    ``offset_s`` is added on reading (and subtracted on writing) to put them on the bag clock.
``Tiers`` is a dict tier name -> its annotations (in file order; a tier may be empty: a
    pair labelled as never interacting).
``annotations_of(data, source) -> (kind, tiers)``
    The annotations of a parsed JSON label file: ``phases`` (labels / results of `analyze`:
    one tier per pair, ``a – b``, each interval an annotation ``phase``), ``actions`` (glove
    labels or `segment`'s segments.json: tier ``actions``, one annotation per segment or per
    run of equal frame labels) or ``controller`` (`learn-controller`'s segments.json: one
    tier per demonstration, the value ``reference R | x P 1039 | y P 1038 | z F 524``).
``labels_of(kind, tiers, source) -> dict``
    The JSON label file of that kind (validated with the suite's own reader for phases).

CSV: a header row ``tier,t_start,t_end,label`` then one annotation per row, times in s; a
row with the tier alone (empty times) is a tier without annotations.
Every reader bounds the file (64 MiB), the annotations (1 000 000), a value (200
characters) and a tier name (200), checks that times are finite with t_start <= t_end, and
names the file and the row or tier of any error on one line.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from interaction_segmenter.common.errors import FileFormatError, read_text_file
from interaction_segmenter.common.types import pair_name
from interaction_segmenter.io.labels import parse_results, results_to_dict
from interaction_segmenter.io.outputs import atomic_path, write_text_atomic

MAX_ANNOTATIONS = 1_000_000
MAX_VALUE_CHARS = 200
PAIR_SEPARATOR = " – "
PHASE_VALUE = "phase"
ACTIONS_TIER = "actions"
CSV_HEADER = ["tier", "t_start", "t_end", "label"]
KINDS = ("phases", "actions", "controller")


@dataclass(frozen=True, order=True)
class Annotation:
    tier: str
    t_start: float  # s on the bag clock
    t_end: float
    value: str


Tiers = dict[str, list[Annotation]]


def tiers_of(annotations: Iterable[Annotation], names: Iterable[str] = ()) -> Tiers:
    """Group `annotations` by tier (each sorted by time); `names` adds tiers left empty."""
    tiers: Tiers = {name: [] for name in names}
    for a in annotations:
        tiers.setdefault(a.tier, []).append(a)
    return {
        name: sorted(items, key=lambda a: (a.t_start, a.t_end)) for name, items in tiers.items()
    }


def all_annotations(tiers: Tiers) -> list[Annotation]:
    return [a for items in tiers.values() for a in items]


def _check(source: str, where: str, tier: str, t0: float, t1: float, value: str) -> Annotation:
    if not tier or len(tier) > MAX_VALUE_CHARS:
        raise FileFormatError(f"{source}: {where}: a tier name of 1 to {MAX_VALUE_CHARS} chars")
    if len(value) > MAX_VALUE_CHARS:
        raise FileFormatError(
            f"{source}: {where}: a label of {len(value)} characters (at most {MAX_VALUE_CHARS})"
        )
    if not (math.isfinite(t0) and math.isfinite(t1)) or t0 > t1:
        raise FileFormatError(f"{source}: {where}: times {t0!r}, {t1!r}: finite, start <= end")
    return Annotation(tier, t0, t1, value)


def _count(source: str, n: int) -> None:
    if n > MAX_ANNOTATIONS:
        raise FileFormatError(f"{source}: more than {MAX_ANNOTATIONS} annotations")


# --- ELAN ------------------------------------------------------------------------------------


def read_eaf(path: str | Path, offset_s: float = 0.0) -> Tiers:
    from pympi import Elan  # only for ELAN files

    source = str(path)
    read_text_file(path)  # the size bound and a readable file before the XML parser runs
    try:
        eaf = Elan.Eaf(source, suppress_version_warning=True)
    except Exception as error:  # pympi raises a bare Exception for XML it cannot parse
        raise FileFormatError(f"{source}: not an ELAN file ({error})") from error
    annotations: list[Annotation] = []
    names = list(eaf.get_tier_names())
    for tier in names:
        if eaf.tiers[tier][1]:  # reference annotations: no times of their own
            rows = eaf.get_ref_annotation_data_for_tier(tier)
        else:
            rows = eaf.get_annotation_data_for_tier(tier)
        _count(source, len(annotations) + len(rows))
        for k, row in enumerate(rows):
            start, end, value = row[0], row[1], row[2]
            if start is None or end is None:
                raise FileFormatError(
                    f"{source}: tier {tier!r}: annotation {k} is not time-aligned"
                )
            annotations.append(
                _check(
                    source,
                    f"tier {tier!r} annotation {k}",
                    tier,
                    start / 1000.0 + offset_s,
                    end / 1000.0 + offset_s,
                    str(value or ""),
                )
            )
    return tiers_of(annotations, names)


def _milliseconds(seconds: float) -> int:
    return round(seconds * 1000.0)


def write_eaf(path: str | Path, tiers: Tiers, offset_s: float = 0.0) -> None:
    from pympi import Elan

    eaf = Elan.Eaf(author="interaction-segmenter")
    eaf.remove_tier("default")
    for tier in tiers:
        eaf.add_tier(tier)
    for a in all_annotations(tiers):
        start, end = _milliseconds(a.t_start - offset_s), _milliseconds(a.t_end - offset_s)
        if start < 0:
            raise FileFormatError(
                f"tier {a.tier!r}: {a.t_start:.3f} s is before the ELAN media start "
                f"({offset_s:g} s): give --offset"
            )
        eaf.add_annotation(a.tier, start, max(end, start), a.value)
    with atomic_path(path) as temporary:
        eaf.to_file(str(temporary), pretty=True)


# --- CSV -------------------------------------------------------------------------------------


def read_csv(path: str | Path, offset_s: float = 0.0) -> Tiers:
    source = str(path)
    try:
        rows = list(csv.reader(io.StringIO(read_text_file(path))))
    except csv.Error as error:  # e.g. a cell over the csv module's 128 KiB field limit
        raise FileFormatError(f"{source}: not a readable CSV file ({error})") from error
    if not rows or [cell.strip() for cell in rows[0]] != CSV_HEADER:
        raise FileFormatError(f"{source}: line 1: expected the header {','.join(CSV_HEADER)}")
    _count(source, len(rows) - 1)
    annotations, names = [], []
    for line, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != 4:
            raise FileFormatError(f"{source}: line {line}: {len(row)} cells, expected 4")
        names.append(row[0].strip())
        if not any(cell.strip() for cell in row[1:]):
            continue  # a tier without annotations
        try:
            t0, t1 = float(row[1]) + offset_s, float(row[2]) + offset_s
        except ValueError as error:
            raise FileFormatError(f"{source}: line {line}: times must be numbers") from error
        annotations.append(_check(source, f"line {line}", row[0].strip(), t0, t1, row[3]))
    return tiers_of(annotations, dict.fromkeys(names))


def csv_text(tiers: Tiers, offset_s: float = 0.0) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_HEADER)
    for tier, items in tiers.items():
        if not items:
            writer.writerow([tier, "", "", ""])
        for a in items:
            writer.writerow([tier, repr(a.t_start - offset_s), repr(a.t_end - offset_s), a.value])
    return buffer.getvalue()


def read_annotations(path: str | Path, offset_s: float = 0.0) -> Tiers:
    suffix = Path(path).suffix.lower()
    if suffix == ".eaf":
        return read_eaf(path, offset_s)
    if suffix == ".csv":
        return read_csv(path, offset_s)
    raise FileFormatError(f"{path}: expected a .eaf or .csv file")


def write_annotations(path: str | Path, tiers: Tiers, offset_s: float = 0.0) -> None:
    suffix = Path(path).suffix.lower()
    if suffix == ".eaf":
        write_eaf(path, tiers, offset_s)
    elif suffix == ".csv":
        write_text_atomic(path, csv_text(tiers, offset_s))
    else:
        raise FileFormatError(f"{path}: expected a .eaf or .csv file")


# --- JSON label files ------------------------------------------------------------------------


def _runs(times: list[float], labels: list[str], source: str) -> list[Annotation]:
    """Per-frame labels as one annotation per run of equal labels (the empty label: none)."""
    if len(times) != len(labels):
        raise FileFormatError(f"{source}: times and labels are not equally long")
    out: list[Annotation] = []
    start = 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            if labels[start] not in ("", "empty"):
                out.append(
                    _check(
                        source,
                        f"labels[{start}]",
                        ACTIONS_TIER,
                        times[start],
                        times[i - 1],
                        str(labels[start]),
                    )
                )
            start = i
    return out


def _controller_value(segment: dict[str, Any]) -> str:
    axes = " | ".join(
        f"{a} {segment['axes'][a]} {float(segment['stiffness'][a]):g}" for a in ("x", "y", "z")
    )
    return f"reference {segment['reference']} | {axes}"


CONTROLLER_VALUE = re.compile(
    r"reference (\S+) \| x ([PF]) (\S+) \| y ([PF]) (\S+) \| z ([PF]) (\S+)"
)


def annotations_of(data: Any, source: str) -> tuple[str, Tiers]:
    if not isinstance(data, dict):
        raise FileFormatError(f"{source}: expected a JSON object")
    try:
        if "phases" in data:
            results, _ = parse_results(data, source)
            pairs = [pair_name(p.a, p.b) for p in results.phases]
            return "phases", tiers_of(
                (
                    _check(source, pair_name(p.a, p.b), pair_name(p.a, p.b), t0, t1, PHASE_VALUE)
                    for p in results.phases
                    for t0, t1 in p.intervals
                ),
                pairs,
            )
        if "demos" in data:
            out = []
            demos = list(data["demos"])
            for demo, content in data["demos"].items():
                for k, s in enumerate(content["segments"]):
                    out.append(
                        _check(
                            source,
                            f"demos.{demo}.segments[{k}]",
                            str(demo),
                            float(s["t_start"]),
                            float(s["t_end"]),
                            _controller_value(s),
                        )
                    )
            return "controller", tiers_of(out, demos)
        if "segments" in data:
            return "actions", tiers_of(
                _check(
                    source,
                    f"segments[{k}]",
                    ACTIONS_TIER,
                    float(s["t_start"]),
                    float(s["t_end"]),
                    str(s["label"]),
                )
                for k, s in enumerate(data["segments"])
            )
        if "times" in data and "labels" in data:
            times = [float(t) for t in data["times"]]
            return "actions", tiers_of(_runs(times, [str(v) for v in data["labels"]], source))
    except (KeyError, TypeError, ValueError, AttributeError) as error:
        if isinstance(error, FileFormatError):
            raise
        raise FileFormatError(f"{source}: not a label file of the suite ({error})") from error
    raise FileFormatError(f"{source}: holds no phases, segments, times + labels or demos")


def labels_of(kind: str, tiers: Tiers, source: str) -> dict[str, Any]:
    annotations = all_annotations(tiers)
    if kind == "phases":
        pairs: dict[tuple[str, str], list[list[float]]] = {}
        for tier, items in tiers.items():
            a_name, sep, b_name = tier.partition(PAIR_SEPARATOR)
            if not sep:
                raise FileFormatError(
                    f"{source}: tier {tier!r}: a phase tier is named 'a{PAIR_SEPARATOR}b'"
                )
            pairs[(a_name, b_name)] = [[a.t_start, a.t_end] for a in items]
        data = {
            "phases": [{"a": a, "b": b, "intervals": sorted(iv)} for (a, b), iv in pairs.items()]
        }
        results, _ = parse_results(data, source)  # order, overlaps and names checked
        return results_to_dict(results)
    if kind == "actions":
        return {
            "segments": [
                {"t_start": a.t_start, "t_end": a.t_end, "label": a.value}
                for a in sorted(annotations, key=lambda a: (a.t_start, a.t_end))
            ]
        }
    if kind == "controller":
        demos: dict[str, dict[str, list[dict[str, Any]]]] = {t: {"segments": []} for t in tiers}
        for a in annotations:
            match = CONTROLLER_VALUE.fullmatch(a.value)
            if not match:
                raise FileFormatError(
                    f"{source}: tier {a.tier!r}: {a.value!r} is not "
                    "'reference R | x P 1000 | y P 1000 | z F 500'"
                )
            ref, mx, kx, my, ky, mz, kz = match.groups()
            demos[a.tier]["segments"].append(
                {
                    "t_start": a.t_start,
                    "t_end": a.t_end,
                    "reference": ref,
                    "axes": {"x": mx, "y": my, "z": mz},
                    "stiffness": {"x": float(kx), "y": float(ky), "z": float(kz)},
                }
            )
        return {"demos": demos}
    raise FileFormatError(f"{source}: unknown kind {kind!r} ({', '.join(KINDS)})")


def guess_kind(tiers: Tiers) -> str | None:
    annotations = all_annotations(tiers)
    if tiers and all(PAIR_SEPARATOR in t for t in tiers):
        return "phases"
    if set(tiers) == {ACTIONS_TIER}:
        return "actions"
    if annotations and all(CONTROLLER_VALUE.fullmatch(a.value) for a in annotations):
        return "controller"
    return None


def check_label_span(path: str | Path, first: float, last: float, tolerance_s: float = 1.0) -> None:
    """A JSON label file of any kind, bounded as every reader here is (value length, count,
    finite ordered times) and lying within the recording [first, last] (plus `tolerance_s`):
    labels on another clock are an error naming the annotation, not silently empty."""
    from interaction_segmenter.common.errors import load_json_file

    source = str(path)
    _, tiers = annotations_of(load_json_file(path), source)
    for tier, items in tiers.items():
        for k, a in enumerate(items):
            if a.t_start < first - tolerance_s or a.t_end > last + tolerance_s:
                raise FileFormatError(
                    f"{source}: {tier} annotation {k} ({a.value!r}): [{a.t_start:.3f}, "
                    f"{a.t_end:.3f}] s lies outside the recording [{first:.3f}, {last:.3f}] s "
                    "(labels on another clock?)"
                )
