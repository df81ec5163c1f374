"""The documents whose figures are generated: README's results table is what
``docs/figures/results.json`` renders to, and docs/RIG.md is what ``ilcrot scenario --sources``
prints. A number typed by hand into either fails here."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ilcrot.experiments.readme import _cell, readme_block, results_table
from ilcrot.experiments.scenario import paper_scenario
from ilcrot.experiments.sources_table import sources_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_the_readme_results_table_is_rendered_from_docs_figures_results_json() -> None:
    results = json.loads((ROOT / "docs" / "figures" / "results.json").read_text(encoding="utf-8"))
    block = readme_block((ROOT / "README.md").read_text(encoding="utf-8"))
    assert block == results_table(results), "README is stale: run `ilcrot demo --out docs/figures --readme README.md`"


def test_results_json_puts_ilcrot_in_the_tables_last_column() -> None:
    results = json.loads((ROOT / "docs" / "figures" / "results.json").read_text(encoding="utf-8"))
    table = results_table(results).splitlines()
    header = next(ln for ln in table if ln.startswith("| |"))
    assert header.rstrip(" |").endswith("ilcrot on the rig")
    for row in results["comparisons"]:
        line = next(ln for ln in table if ln.startswith(f"| {row['quantity']} |"))
        assert line.split("|")[-2].strip() == _cell(row["ours"], row["unit"]), row["quantity"]


def test_docs_rig_md_is_the_sources_table_of_the_paper_scenario() -> None:
    text = (ROOT / "docs" / "RIG.md").read_text(encoding="utf-8")
    assert text == sources_markdown(paper_scenario()), "docs/RIG.md is stale: run `ilcrot scenario --sources --out docs/RIG.md`"


def test_every_fitted_parameter_says_to_what() -> None:
    from ilcrot.experiments.sources_table import scenario_sources

    fitted = [s for s in scenario_sources(paper_scenario()) if s.kind == "fitted"]
    assert fitted, "the rig has parameters fitted to the paper (the 850 um orbit, the 51 deg lag): they must say so"
    for s in fitted:
        assert len(s.source.split(":", 1)[1].strip()) > 20, s.key  # "fitted: <to what>"


@pytest.mark.parametrize("doc", ["README.md", "docs/RIG.md", "docs/ARCHITECTURE.md"])
def test_product_documents_point_to_nothing_outside_the_repository(doc: str) -> None:
    text = (ROOT / doc).read_text(encoding="utf-8")
    for outside in ("../shared", "RIG_SOURCES", "seed/000_"):
        assert outside not in text, f"{doc} cites {outside}"


def _writer():  # noqa: ANN202
    import importlib.util

    spec = importlib.util.spec_from_file_location("_record", ROOT / "benchmarks" / "_record.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("doc", ["BENCHMARKS.md", "RELIABILITY.md"])
def test_generated_figures_in_the_documents_are_the_writers_records(doc: str) -> None:
    w = _writer()
    records = w.load()
    text = (ROOT / doc).read_text(encoding="utf-8")
    assert w.block(text) == w.render(records, doc), f"{doc} is stale or edited by hand: run `python benchmarks/_record.py render`"
    mine = [r for r in records if r["doc"] == doc]
    assert mine, f"{doc} has no generated figure"
    for r in mine:
        assert r["command"].split()[0] in ("ilcrot", "python", "scripts/mutants.sh", "cargo"), r
        assert len(r["date"]) == len("2026-01-01 00:00") and r["date"][4] == "-", r


def test_the_writer_replaces_a_figure_and_keeps_the_others(tmp_path: Path) -> None:
    w = _writer()
    recs = w.record([], "BENCHMARKS.md", "a", "first", 1.5, "ms", "python x.py", "2026-01-01 00:00")
    recs = w.record(recs, "RELIABILITY.md", "b", "second", 3, "", "ilcrot faults", "2026-01-01 00:00")
    recs = w.record(recs, "BENCHMARKS.md", "a", "first", 2.25, "ms", "python x.py", "2026-01-02 00:00")
    assert [(r["key"], r["value"]) for r in recs] == [("b", 3), ("a", 2.25)]
    for doc in w.DOCS:
        (tmp_path / doc).write_text(f"# {doc}\n\nbefore\n{w.BEGIN}\nold 9.9\n{w.END}\nafter\n", encoding="utf-8")
    w.write_docs(recs, tmp_path)
    text = (tmp_path / "BENCHMARKS.md").read_text(encoding="utf-8")
    assert "| first | 2.25 ms | `python x.py` | 2026-01-02 00:00 |" in text
    assert "old 9.9" not in text and "second" not in text and text.endswith("after\n")
    with pytest.raises(ValueError, match="command"):
        w.record([], "BENCHMARKS.md", "a", "x", 1, "", " ", "d")
    with pytest.raises(ValueError, match="doc"):
        w.record([], "README.md", "a", "x", 1, "", "python x.py", "d")
