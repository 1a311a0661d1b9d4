"""The measurement journal (docs/notes/): every dated section says where its figures come from."""

from __future__ import annotations

import re

from conftest import ROOT

NOTES = ROOT / "docs" / "notes"


def test_every_notes_section_states_its_provenance():
    missing = []
    for path in sorted(NOTES.glob("*.md")):
        if path.name == "README.md":
            continue
        lines = path.read_text().splitlines()
        for i, line in enumerate(lines):
            if re.match(r"^#{2,3} ", line):
                following = next((l for l in lines[i + 1:] if l.strip()), "")
                if not following.startswith("*Provenance:"):
                    missing.append(f"{path.name}: {line}")
    assert not missing, ("sections without a provenance line (command and commit, or 'not recorded'): "
                         + "; ".join(missing))


def test_notes_index_lists_every_file():
    index = (NOTES / "README.md").read_text()
    unlisted = [p.name for p in NOTES.glob("*.md") if p.name != "README.md" and f"({p.name})" not in index]
    assert not unlisted, f"docs/notes/README.md does not list {unlisted}"
