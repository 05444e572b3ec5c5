"""What the docs state about the code, checked against the code: no file cites a document the
repository does not hold, and docs/control.md gives the default the settings use."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

from interaction_segmenter.control.settings import ControlSettings

REPO = Path(__file__).resolve().parents[2]


def _tracked_text_files() -> list[Path]:
    listed = subprocess.run(
        ["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout.split()
    suffixes = {".py", ".md", ".yaml", ".txt", ".toml", ".cfg", ".xml"}
    return [REPO / name for name in listed if Path(name).suffix in suffixes]


def test_no_file_cites_a_document_the_repository_lacks() -> None:
    cited = re.compile(r"\b([A-Z][A-Z_]+\.md)\b")
    missing = []
    for path in _tracked_text_files():
        for name in set(cited.findall(path.read_text(encoding="utf-8", errors="replace"))):
            if not (REPO / name).exists() and not (path.parent / name).exists():
                missing.append(f"{path.relative_to(REPO)}: {name}")
    assert missing == []


def test_control_doc_states_the_normalisation_default_of_the_code() -> None:
    text = (REPO / "docs" / "control.md").read_text(encoding="utf-8")
    row = re.search(r"^\| `normalisation` \| (\w+) \|", text, re.MULTILINE)
    assert row is not None and row.group(1) == ControlSettings().normalisation
