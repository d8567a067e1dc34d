"""The report: every referenced file exists, every figure has data, the study comparison is
there with its ratios, and the page loads in a real (headless) browser."""

import os
import re
import shutil

import pandas as pd
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.analysis.statics import static_mesh_force
from rackdyn.validation.reference import study_reference

from rackdyn.app.report import build_report


def test_study_interpolation_and_static_force():
    assert study_reference("mesh_force_mean", 50) == pytest.approx(6e3)
    assert study_reference("mesh_force_mean", 150) == pytest.approx(16.5e3)
    assert study_reference("mesh_force_mean", 300) is None  # the study reports 50-250
    # 28,973 kg at 50 permille: 14.2 kN grade force + 0.57 kN resistance, 2 pinions, cos 14
    assert static_mesh_force(default_case(), 0.05) == pytest.approx(
        (14194 + 0.002 * 28973 * 9.81 * 0.99875) / 2 / 0.97030, rel=1e-3)


def _tidy(rows):
    """A tidy sweep table (rackdyn.app.sweep.collect's columns) from (method, sweep, grade
    permille, speed km/h, quantity, value) rows."""
    df = pd.DataFrame(rows, columns=["method", "sweep", "grade_permille", "speed_kmh",
                                     "quantity", "value"])
    df["unit"] = "-"
    return df


def test_summary_of_a_known_sweep():
    """The figures to quote from a table whose answers are known: the study's mean mesh
    force is 6 kN at 50 and 27 kN at 250 permille (validation/study_values.toml), so twice it
    gives ratios 2 and 2; the largest values and where they occur are the planted ones."""
    from rackdyn.validation.sections import summary_table

    case = default_case()  # operating point 100 permille, 30 km/h
    rows = []
    for m, k in (("analytical", 2.0), ("iso", 3.0)):
        for sweep, g, v in (("grade", 50, 30), ("grade", 250, 30), ("speed", 100, 20),
                            ("speed", 100, 30)):
            mean = {50: 6e3, 250: 27e3}.get(g, 15e3) * k
            rows += [(m, sweep, g, v, "mesh_force_mean", mean),
                     (m, sweep, g, v, "mesh_force_rms", 1e3 * k),
                     (m, sweep, g, v, "wheel_vertical_force_max", 40e3 + g + v),
                     (m, sweep, g, v, "wheel_lateral_force_max", 5e3 - g),
                     (m, sweep, g, v, "sperling_vertical_max", 1.0 + v / 100),
                     (m, sweep, g, v, "sperling_lateral_max", 1.5),
                     (m, sweep, g, v, "derailment_coefficient_max", g / 1000)]
    s = summary_table(case, _tidy(rows))
    assert s.loc["mean mesh force per pinion", "analytical"] == 30e3
    assert s.loc["mean mesh force per pinion", "iso"] == 45e3
    assert "statics 14.87 kN" in s.loc["mean mesh force per pinion", "reference"]
    assert s.loc["largest wheel vertical force", "iso"] == 40e3 + 250 + 30
    assert s.loc["largest wheel vertical force", "where"] == "250 permille, 30 km/h"
    assert s.loc["largest wheel lateral force", "where"] == "50 permille, 30 km/h"
    assert s.loc["derailment coefficient Q/P, largest", "analytical"] == 0.25
    assert "below 0.8 (the study)" in s.loc["derailment coefficient Q/P, largest", "reference"]
    low = "mean mesh force / the study's, lowest over the grade sweep"
    high = "mean mesh force / the study's, highest over the grade sweep"
    assert s.loc[low, "analytical"] == pytest.approx(2.0)
    assert s.loc[high, "iso"] == pytest.approx(3.0)
    assert set(s.section) == {"5", "6"}


def test_headings_ids_and_nested_contents(tmp_path):
    from html.parser import HTMLParser

    from rackdyn.validation.sections import heading_id

    from rackdyn.app.report import _Page

    assert heading_id("6. Comparison with the study") == "s6"
    assert heading_id("7.3 Mesh force spectrum") == "s7-3" and heading_id("5") == "s5"
    assert heading_id("Tooth root stress, ISO 6336-3") == "tooth-root-stress-iso-6336-3"
    page = _Page(tmp_path)
    for text, level in (("1. Geometry", 2), ("7. Flexible track", 2), ("7.1 Receptance", 3),
                        ("7.2 Sweeps", 3), ("8. Drive", 2)):
        page.h(text, level)

    class Tree(HTMLParser):
        def __init__(self):
            super().__init__()
            self.depth, self.links = 0, []

        def handle_starttag(self, tag, attrs):
            self.depth += tag == "ul"
            if tag == "a":
                self.links.append((self.depth, dict(attrs)["href"]))

        def handle_endtag(self, tag):
            self.depth -= tag == "ul"

    tree = Tree()
    tree.feed(page.contents())
    assert tree.links == [(1, "#s1"), (1, "#s7"), (2, "#s7-1"), (2, "#s7-2"), (1, "#s8")]
    assert tree.depth == 0


def test_log_floor_is_a_fraction_of_the_largest_line():
    """A spectrum of two lines over 1e-15 noise: the axis stops at the floor, not the noise."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from rackdyn.validation.sections import STIFFNESS_SPECTRUM_FLOOR, log_floor

    f = np.arange(1.0, 50.0)
    a = np.full_like(f, 1e-15 * 200.0)
    a[9], a[19] = 200.0, 30.0
    fig, ax = plt.subplots()
    ax.semilogy(f, a)
    assert ax.get_ylim()[0] < 1e-12  # matplotlib's own scale follows the noise
    assert log_floor(ax, a.max(), STIFFNESS_SPECTRUM_FLOOR) == pytest.approx(0.02)
    assert ax.get_ylim()[0] == pytest.approx(0.02) and ax.get_ylim()[1] > 200.0
    plt.close(fig)


@pytest.fixture(scope="module")
def small_report(tmp_path_factory):
    """A small report (two methods, two grades, two speeds, 0.5 s runs): index.html's path."""
    out = tmp_path_factory.mktemp("report")
    return build_report(default_case(), out, ("analytical", "iso"), grades=[0.05, 0.25],
                        speeds=[20 / 3.6, 30 / 3.6], duration=0.5, workers=1, progress=False,
                        rom_error_duration=0.5)


@pytest.mark.slow
def test_small_report_is_complete(small_report):
    index = small_report
    tmp_path = index.parent
    text = index.read_text()
    refs = re.findall(r'(?:src|href)="?\'?([^"\'> ]+\.(?:png|csv))', text)
    assert len(refs) > 20
    for ref in refs:
        path = tmp_path / ref
        assert path.exists(), ref
        assert path.stat().st_size > (3000 if ref.endswith(".png") else 50), ref
    pngs = [r for r in refs if r.endswith(".png")]
    assert all((tmp_path / r).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for r in pngs)
    cmp = pd.read_csv(tmp_path / "tables" / "study_comparison.csv")
    assert {"model_kN", "study_kN", "ratio_model_to_study"} <= set(cmp.columns)
    assert len(cmp) == 2 * 2 * 2  # mean and RMS, 2 grades, 2 methods
    assert "Comparison with the study" in text and "f_m" in text
    drive = pd.read_csv(tmp_path / "tables" / "drive_configurations.csv")
    assert {"mesh_force_mean_hand_kN", "study_mesh_force_mean_kN",
            "axle_load_transfer_front_bogie_hand_kN"} <= set(drive.columns)
    assert set(drive.grade_permille) == {50.0, 250.0}
    sweep = pd.read_csv(tmp_path / "tables" / "drive_mounting_speed_sweep.csv")
    assert set(sweep.mounting) == {"bogie frame", "leading axle"} and len(sweep) == 4
    # the frame-mounted pinion is the case: its rows are the sweep's (not run again)
    tidy = pd.read_csv(tmp_path / "sweep" / "sweep.csv")
    at = tidy[(tidy.method == "analytical") & (tidy.quantity == "mesh_force_rms")
              & (tidy.grade_permille == 1e3 * default_case().operation.grade)]
    frame = sweep[sweep.mounting == "bogie frame"].set_index("speed_kmh")
    for v, value in zip(at.speed_kmh, at.value, strict=True):
        # the page's tables hold 4 significant digits (rounding: at most 5e-4 relative)
        assert frame.loc[v, "mesh_force_rms_kN"] == pytest.approx(value / 1e3, rel=5e-4)
    assert "Drive configurations" in text and "study's 6.0 kN lies" in text
    assert "Rack systems" not in text  # only when asked, or for a rack that is not Strub
    assert "figures/track_receptance.png" in refs and "tables/track_receptance.csv" in refs
    # lumped against flexible at every point of both sweeps, the flexible spectrum,
    # the flexible grade sweep against the study, the ROM error of every method
    for sweep, points in (("grade", {50.0, 250.0}), ("speed", {20.0, 30.0})):
        side = pd.read_csv(tmp_path / "tables" / f"track_comparison_{sweep}.csv")
        assert set(side.iloc[:, 0]) == points
        both = [c for c in side.columns if c.startswith("mesh_force_rms_")]
        assert {"mesh_force_rms_lumped_N", "mesh_force_rms_flexible_N"} <= set(both)
        assert side[both].notna().all().all()
        assert f"figures/track_comparison_{sweep}.png" in refs
    peaks = pd.read_csv(tmp_path / "tables" / "mesh_force_peaks_flexible.csv")
    assert set(peaks.track_model) == {"lumped", "flexible"}
    f_m = peaks[(peaks.track_model == "flexible") & (peaks.label == "f_m")]
    assert f_m.nominal_frequency_Hz.iloc[0] == pytest.approx(30 / 3.6 / 0.1, rel=1e-3)  # %.4g
    flex = pd.read_csv(tmp_path / "tables" / "study_comparison_flexible.csv")
    assert set(flex.track_model) == {"flexible", "lumped"} and len(flex) == 2 * 2 * 2
    err = pd.read_csv(tmp_path / "tables" / "rom_error.csv")
    assert set(err.method) == {"analytical", "iso"}
    assert {"series", "table"} <= set(err.stiffness)
    assert (err[err.stiffness == "table"].mesh_force_rms_error_percent == 0).all()
    assert "What the flexible track changes" in text and "flexible track at the case" in text
    # strength and life from the sweep's life summaries (no rerun): K_v,sim at every point of
    # both methods' sweeps, damage per year per part with the governing one
    kv = pd.read_csv(tmp_path / "tables" / "strength_dynamic_factor.csv")
    assert len(kv) == 2 * 4 and set(kv.method) == {"analytical", "iso"}
    dmg = pd.read_csv(tmp_path / "tables" / "strength_damage.csv")
    assert {"pinion_damage_per_year", "rack_tooth_damage_per_year",
            "rack_fastener_damage_per_year", "governing"} <= set(dmg.columns)
    assert "figures/strength_stress_histories.png" in refs and "Strength and life" in text
    # the contents and the summary: every in-page link has its target
    ids = set(re.findall(r"id='([^']+)'", text)) | set(re.findall(r'id="([^"]+)"', text))
    anchors = re.findall(r"href='#([^']+)'", text)
    assert {"s1", "s6", "s7-3", "s10", "s11", "summary", "contents"} <= ids
    assert len(anchors) >= 20 and set(anchors) <= ids
    summary = pd.read_csv(tmp_path / "tables" / "summary.csv").set_index("figure")
    op = default_case().operation
    # the mean mesh force at the case's point against the hand statics (measured 0.07 % off
    # over 0.5 s runs; the 20 s report: 14.86 against 14.87 kN)
    statics = static_mesh_force(default_case(), op.grade)
    for m in ("analytical", "iso"):
        assert summary.loc["mean mesh force per pinion", m] == pytest.approx(statics, rel=0.02)
        # the largest wheel load is above the static load of a wheel, m g cos(theta) / 8
        assert summary.loc["largest wheel vertical force", m] > 28973 * 9.81 * 0.96 / 8
    # the report's output estimate against what it wrote
    from rackdyn.app.limits import report_estimate
    from rackdyn.app.report import FIGURE_VARIABLES

    est = report_estimate(default_case(), ("analytical", "iso"), [0.05, 0.25],
                          [20 / 3.6, 30 / 3.6], 0.5, 1, history_variables=FIGURE_VARIABLES)
    size = sum(p.stat().st_size for p in tmp_path.rglob("*") if p.is_file())
    assert size <= est.output_bytes <= 4 * size


#: Flags for a headless Chromium that talks to nothing but the page (no sandbox: CI runs as
#: root, where Chromium refuses its sandbox).
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync"]


def _cannot_run(reason: str):
    """Skip with the reason; under CI (.ci/run installs Chromium) it is a failure."""
    if os.environ.get("CI"):
        pytest.fail(f"browser test cannot run in CI: {reason}")
    pytest.skip(reason)


def _chromium() -> str:
    path = os.environ.get("RACKDYN_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    if not os.path.exists(path):
        _cannot_run(f"no Chromium at {path} (Debian: apt-get install chromium; .ci/run installs "
                    "it; or set RACKDYN_CHROMIUM to a Chromium executable)")
    return path


#: The folder budget of a default report (20 s runs) [bytes], and the share of it the kept
#: time histories may take (the rest: figures, tables, the sweeps' and studies' parts).
REPORT_BUDGET = 30e6
HISTORY_BUDGET = 10e6


@pytest.mark.slow
def test_small_report_stays_within_the_folder_budget_scaled_to_it(small_report):
    """The kept histories hold only the variables the figures read (the mesh force and the
    pinion's rack position), and their bytes follow from the record: per kept point (each
    method's reference point and the lumped track's) time float64 + 2 pinions x 2 variables
    float32 per sample. Scaled from the
    small report's 0.5 s runs to 20 s, histories and the rest stay within the 30 MB budget;
    all channels (about 100 float32 per sample) would break the history budget."""
    from rackdyn.rom.dynamics.simulate import read_histories

    from rackdyn.app.report import FIGURE_VARIABLES

    out = small_report.parent
    files = [p for p in out.rglob("*") if p.is_file()]
    hist = [p for p in files if p.name.endswith("_histories.parquet")]
    assert len(hist) == 3  # analytical and iso at the case's point, and the lumped track's
    for p in hist:
        assert sorted(read_histories(p).data_vars) == sorted(FIGURE_VARIABLES)
    hist_bytes = sum(p.stat().st_size for p in hist)
    rest = sum(p.stat().st_size for p in files) - hist_bytes
    samples = round(0.5 / 2e-4) + 1
    per_sample = 8 + len(FIGURE_VARIABLES) * 2 * 4
    assert hist_bytes < 1.2 * len(hist) * samples * per_sample + 3 * 20e3  # + file metadata
    scale = 20.0 / 0.5
    assert hist_bytes * scale < HISTORY_BUDGET
    assert rest < REPORT_BUDGET - HISTORY_BUDGET, rest
    # every channel instead (the full histories) would not fit the scaled budget
    assert len(hist) * samples * (8 + 100 * 4) * scale > HISTORY_BUDGET


@pytest.mark.slow
def test_report_page_loads_in_a_browser(small_report):
    try:
        from playwright.sync_api import Error, sync_playwright
    except ImportError:
        _cannot_run("Python playwright is not installed (pip install -e '.[test]')")
    executable = _chromium()
    failed: list[str] = []
    with sync_playwright() as pw:
        try:
            browser = pw.chromium.launch(executable_path=executable, args=CHROMIUM_FLAGS,
                                         headless=True)
        except Error as exc:
            _cannot_run(f"Chromium at {executable} does not start: {exc}")
        try:
            page = browser.new_page()
            page.on("requestfailed", lambda r: failed.append(f"{r.url}: {r.failure}"))
            page.on("response", lambda r: r.status >= 400 and failed.append(f"{r.url}: {r.status}"))
            page.goto(small_report.as_uri(), wait_until="load")
            images = page.eval_on_selector_all(
                "img", "els => els.map(e => [e.getAttribute('src'), e.complete, e.naturalWidth])")
            title = page.title()
            # every link of the contents list and of the summary finds its section
            links = page.eval_on_selector_all(
                "nav#contents a, #summary a[href^='#']",
                "els => els.map(e => [e.getAttribute('href'), e.textContent, "
                "!!document.getElementById(e.getAttribute('href').slice(1))])")
            page.click("#summary a[href='#s6']")
            hash_after, top = page.evaluate(
                "() => [location.hash, document.getElementById('s6').getBoundingClientRect()"
                ".top]")
            contents_first = page.eval_on_selector("nav#contents a", "e => e.textContent")
        finally:
            browser.close()
    assert title == "rackdyn comparison report"
    assert len(images) >= 10  # stiffness, Fourier, spectra and one per sweep quantity
    broken = [src for src, complete, width in images if not complete or width <= 0]
    assert broken == [], f"images that did not load: {broken}"
    assert failed == [], f"failed requests: {failed}"
    assert len(links) >= 20 and [h for h, _, found in links if not found] == []
    assert {h for h, _, _ in links} >= {"#s1", "#s5", "#s6", "#s10"}
    assert contents_first == "1. Geometry"
    assert hash_after == "#s6" and abs(top) < 50  # the click scrolled to the section
