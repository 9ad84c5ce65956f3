"""The docs' tables of measured numbers are what benchmarks/render_docs.py writes
from the committed results: a block that differs (a number edited by hand, a
result re-measured without re-rendering), that names a table without a
renderer or without a results file, fails here. No benchmark runs: only the
committed ``benchmarks/results/*.json`` are read."""

from __future__ import annotations

import json
import re
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import render_docs  # noqa: E402
from tables import TABLES, results_name  # noqa: E402

BLOCKS = [block for path in render_docs.documents() for block in render_docs.blocks(path)]


def test_the_docs_have_generated_tables() -> None:
    assert len(BLOCKS) >= 20
    assert {b.path.name for b in BLOCKS} >= {"results.md", "benchmarks.md", "meshes.md",
                                             "sweeps.md", "disk-certificate.md"}


@pytest.mark.parametrize("block", BLOCKS, ids=[f"{b.path.name}:{b.name}" for b in BLOCKS])
def test_committed_block_is_what_the_results_give(block: render_docs.Block) -> None:
    assert block.rendered is not None, f"{block.path.name}: {block.problem}"
    assert block.committed == block.rendered, (
        f"{block.path.name}: table {block.name} differs from benchmarks/results/"
        f"{results_name(block.name)}.json; run python benchmarks/render_docs.py")


def test_every_renderer_is_used_in_the_docs() -> None:
    assert sorted(set(TABLES) - {b.name for b in BLOCKS}) == []


def test_no_table_comes_from_an_interrupted_run() -> None:
    for name in sorted({results_name(b.name) for b in BLOCKS}):
        data = json.loads((render_docs.RESULTS / f"{name}.json").read_text())
        assert data.get("complete", True) is True, f"{name}.json is an interrupted run"


# --- the machinery, on copies ---------------------------------------------------------------

def _copy_with_results(tmp_path: Path) -> tuple[Path, Path]:
    """A copy of docs/sweeps.md and of the results it needs."""
    results = tmp_path / "results"
    results.mkdir()
    shutil.copy(render_docs.RESULTS / "smallest_sphere_vs_palm.json", results)
    doc = tmp_path / "sweeps.md"
    shutil.copy(ROOT / "docs" / "sweeps.md", doc)
    return doc, results


def test_an_edited_number_makes_its_block_stale(tmp_path: Path) -> None:
    doc, results = _copy_with_results(tmp_path)
    assert not any(b.stale for b in render_docs.blocks(doc, results))
    text = doc.read_text()
    start = text.index("<!-- table: smallest_sphere_vs_palm -->")
    body = text[start:text.index("<!-- /table -->", start)]
    number = re.search(r"\| (\d+) \|", body)
    assert number is not None
    edited = body.replace(number[0], f"| {int(number[1]) + 1} |", 1)
    doc.write_text(text.replace(body, edited))
    stale = [b.name for b in render_docs.blocks(doc, results) if b.stale]
    assert stale == ["smallest_sphere_vs_palm"]
    assert render_docs.rewrite(doc, results)  # and rendering mends it
    assert doc.read_text() == text


def test_a_changed_result_makes_its_block_stale(tmp_path: Path) -> None:
    doc, results = _copy_with_results(tmp_path)
    source = results / "smallest_sphere_vs_palm.json"
    data = json.loads(source.read_text())
    data["designs"] += 1
    source.write_text(json.dumps(data))
    assert [b.name for b in render_docs.blocks(doc, results) if b.stale] == [
        "smallest_sphere_vs_palm"]


def test_unknown_table_and_missing_results_are_reported(tmp_path: Path) -> None:
    doc = tmp_path / "page.md"
    doc.write_text("<!-- table: no_such_table -->\n| x |\n<!-- /table -->\n\n"
                   "<!-- table: speed -->\n| y |\n<!-- /table -->\n")
    found = {b.name: b for b in render_docs.blocks(doc, tmp_path)}  # no results in tmp_path
    assert found["no_such_table"].stale and "no renderer" in found["no_such_table"].problem
    assert found["speed"].stale and "no results file" in found["speed"].problem
    assert not render_docs.rewrite(doc, tmp_path)  # left as they are


def test_check_exits_1_naming_the_stale_block(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    doc, results = _copy_with_results(tmp_path)
    doc.write_text(doc.read_text().replace("| 629 |", "| 628 |", 1))
    monkeypatch.setattr(render_docs, "documents", lambda: [doc])
    monkeypatch.setattr(render_docs, "RESULTS", results)
    monkeypatch.setattr(render_docs, "ROOT", tmp_path)
    assert render_docs.main(["--check"]) == 1
    assert "sweeps.md: table smallest_sphere_vs_palm" in capsys.readouterr().err


# --- no hand-typed measured numbers ---------------------------------------------------------

#: Tables outside generated blocks that are allowed decimals: definitions, not measurements.
DEFINITIONS = ("docs/reference.md",)


def test_no_table_of_measured_numbers_outside_a_generated_block() -> None:
    """A table row with a decimal number or a time, outside a generated block,
    is a hand-typed measurement."""
    measured = re.compile(r"\d\.\d|\d ?(ms|s|min)\b")
    found = []
    for path in render_docs.documents():
        if str(path.relative_to(ROOT)) in DEFINITIONS:
            continue
        text = render_docs.BLOCK.sub("", path.read_text())
        found += [f"{path.name}: {line}" for line in text.splitlines()
                  if line.startswith("|") and measured.search(line)]
    assert found == []
