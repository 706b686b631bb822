"""Numbers the docs quote, kept true by the code that produces them."""

from __future__ import annotations

from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _page(name: str) -> str:
    return " ".join((DOCS / name).read_text(encoding="utf-8").split())


def test_the_card_page_quotes_the_recognition_margin_of_the_shipped_table():
    from ceilnav.ceilings import recognition_margin_m

    assert f"the recognition margin, {1000 * recognition_margin_m():.1f} mm" in _page("maps.md")


def test_the_map_page_quotes_the_zone_vertex_cap():
    from ceilnav.sim.floor import MAX_ZONE_VERTICES

    assert f"`ceilnav.sim.floor.MAX_ZONE_VERTICES`, {MAX_ZONE_VERTICES}, vertices" in _page(
        "maps.md")


def test_every_page_is_linked_from_the_readme():
    readme = (DOCS.parent / "README.md").read_text(encoding="utf-8")
    for page in sorted(DOCS.glob("*.md")):
        assert f"(docs/{page.name})" in readme, page.name
