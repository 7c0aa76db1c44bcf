"""One check of an experiment's judged results, shared by the per-system experiment tests.

``assert_judged(res, errata_file, open_mismatches=...)``: every comparison is a match, or explained by an
entry of ``errata_file`` that exists and prints mjarm's value (:func:`mjarm.report.erratum_states_value`,
the report's own check), or one of the named open mismatches; every cross-validation is within its
tolerance.  An "explained" status alone bounds nothing (any value can cite an erratum), so the value
must be the one its erratum states.
"""
from pathlib import Path

from mjarm.report import errata_sections, erratum_states_value

ERRATA_DIR = Path(__file__).resolve().parents[1] / "docs" / "errata"


def assert_judged(res, errata_file: str, *, open_mismatches=()) -> None:
    text = (ERRATA_DIR / errata_file).read_text()
    sections = errata_sections([{"text": text}])
    for c in res.comparisons:
        if c.status == "mismatch":
            assert c.id in open_mismatches, f"{c.id}: mismatch ({c.value} vs {c.source_value})"
            continue
        assert c.status in ("match", "explained"), f"{c.id}: status {c.status!r}"
        if c.status == "explained":
            assert c.errata in sections, f"{c.id} cites {c.errata}, not in {errata_file}"
            assert erratum_states_value(sections[c.errata], c.value), (
                f"{c.id}: {c.errata} does not state mjarm's value {c.value}")
    for k, cv in res.crossval.items():
        assert cv["max_error"] <= cv["tolerance"], f"crossval {k}: {cv}"
