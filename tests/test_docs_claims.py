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


def _bench_block() -> list[str]:
    text = (DOCS / "performance.md").read_text(encoding="utf-8")
    begin, end = "<!-- bench --markdown: begin -->", "<!-- bench --markdown: end -->"
    assert text.count(begin) == 1 and text.count(end) == 1
    return text[text.index(begin) + len(begin):text.index(end)].strip().splitlines()


def _fake_report() -> dict:
    vision = [{"frames": f, "ceiling": c, "observe_classify_ms": 0.3, "ratio": 2.0,
               "carried_ms": 0.2, "carried_ratio": 3.0, "tracked_ms": 0.25,
               "tracked_ratio": 2.5, "aruco_ms": 0.6}
              for f in ("realistic camera", "noise-free")
              for c in ("plain", "tile grid, light bars")]
    from ceilnav.cli.bench import MARKDOWN_ROWS

    mission = {"real_time_factor": 100.0, "median_real_time_factor": 90.0}
    return {"header": "`python -m ceilnav bench --markdown` ...", "vision": vision,
            "ekf": {"predict_us": 80.0, "update_us": 70.0},
            "missions": {label: mission for label in MARKDOWN_ROWS[1:5]},
            "process": {"min_s": 0.4, "median_s": 0.5},
            "legs": {"geometric_legs_per_s": 900.0, "workers": 2},
            "surveys": {label: {"sim": sim, "wall_time_s": 7.0, "median_wall_time_s": 7.5,
                                "cpu_time_s": 3.5, "solve_time_s": 0.2}
                        for sim, label in zip(("kinematic", "physics"), MARKDOWN_ROWS[7:9],
                                              strict=True)}}


def test_the_performance_page_is_the_bench_commands_markdown():
    from ceilnav.cli.bench import markdown_report

    block = _bench_block()
    assert block[0].startswith("`python -m ceilnav bench --markdown`")
    want = markdown_report(_fake_report()).splitlines()

    def labels(lines):  # each table row's first cell, the headers, the targets line
        return [ln.split("|")[1].strip() if ln.startswith("|") else ln.split(":")[0]
                for ln in lines[1:]]

    assert labels(block) == labels(want)
    assert [ln.count("|") for ln in block[1:]] == [ln.count("|") for ln in want[1:]]
    assert block[2] == want[2]  # the vision table's columns: the same frames and ceilings


def test_bench_markdown_prints_the_tables_and_nothing_else(capsys):
    from ceilnav.cli import main

    assert main(["bench", "--markdown", "--frames", "2", "--repeats", "1", "--no-mission"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out[0].startswith("`python -m ceilnav bench --markdown` (2 frames, 1 repeats")
    assert out[2].startswith("| vision, ms per frame") and out[-1].startswith("| EKF per frame")
    assert all(ln.startswith("|") or ln.startswith("Targets:") or not ln for ln in out[1:])


def test_the_physics_page_quotes_the_analytic_failure_rates():
    from ceilnav.experiments.legs import acquisition_failure

    page = _page("physics.md")
    for leg_m in (6.0, 8.0, 10.0):
        averaged = acquisition_failure(leg_m, travel_rad=None)
        worst = acquisition_failure(leg_m)
        assert f"| {leg_m:g} m | {averaged:.1e} | {worst:.1e} |" in page, leg_m


def test_the_physics_page_quotes_spacings_of_the_committed_chart():
    """Every 'X m [lo, hi]' in the page's summary of the chart is a cell of its table."""
    import re

    from ceilnav import results
    from ceilnav.experiments.legs import spacing_table

    text = " ".join((DOCS / "physics.md").read_text(encoding="utf-8").split())
    summary = text[text.index("What the committed chart says"):text.index("These hold for")]
    quoted = set(re.findall(r"\d+\.\d m \[\d+\.\d, \d+\.\d\]", summary))
    table = spacing_table(results.load_study("physics_spacing_chart").records)
    assert len(quoted) >= 10
    assert quoted <= set(re.findall(r"\d+\.\d m \[\d+\.\d, \d+\.\d\]", table))


def test_the_estimation_page_quotes_the_committed_method_chart():
    """Every 'X m [lo, hi]' and 'N % [lo, hi]' in the bullets under the table is a cell of it."""
    import re

    from ceilnav import results
    from ceilnav.experiments.legs import headline_table

    text = " ".join((DOCS / "estimation.md").read_text(encoding="utf-8").split())
    start = text.index("On an ideal robot no sensor moves the spacing")
    end = text.index("## A realistic compass")
    bullets = text[start:end]
    pattern = r"\d+(?:\.\d+)? (?:m|%) \[\d+(?:\.\d+)?, \d+(?:\.\d+)?\]"
    quoted = set(re.findall(pattern, bullets))
    table = headline_table(results.load_study("estimation_method_chart").records)
    assert len(quoted) >= 8
    assert quoted <= set(re.findall(pattern, table)), quoted - set(re.findall(pattern, table))


def test_the_map_page_quotes_the_committed_boundary_check():
    from ceilnav import results

    rec = results.load_study("fast_path_boundary").records
    cam, fast = rec["camera"], rec["fast"]
    page = _page("maps.md")
    assert (f"{cam['failed']} of {cam['n']} driven in the pymunk sandbox with every frame "
            f"rendered and read by the vision failed ({100 * cam['failed'] / cam['n']:.1f} %, "
            f"95 % interval {100 * cam['low']:.2f}–{100 * cam['high']:.1f} %)") in page
    assert (f"against {fast['failed']} of {fast['n']:,} batched legs "
            f"({100 * fast['failed'] / fast['n']:.2f} %, {100 * fast['low']:.2f}–"
            f"{100 * fast['high']:.2f} %) and the analytic model's "
            f"{100 * rec['analytic_failure']:.2f} %") in page
    assert (f"same verdict on all {cam['n']} legs (they differ on {cam['frames_differ']} of "
            f"its {cam['frames']:,} frames)") in page
