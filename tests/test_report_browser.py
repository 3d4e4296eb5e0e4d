"""The browser report in real headless Chromium: offline pages, the map's click, tables, players.

Two reports are built by ``wtsj report``: of the bundled CMU sample (AMC) and of four real Bandai
walks at 30 fps (BVH, joined at 120 fps) beside a broken file. Expected values come from the
readers (``wtsj query --format json``), from the splice files the report offers for download
(read back by bvhio, an independent BVH reader, and by the AMC reader), never from the report.
"""
from __future__ import annotations

import contextlib
import io
import json
import time

import numpy as np
import pytest

from .browser import console_problems, open_page, requested_urls, screenshot
from .mocap_helpers import bvhio_world_positions


def _report(*argv):
    from jobs.cli import main

    output = io.StringIO()
    with contextlib.redirect_stdout(output):
        code = main(["report", *map(str, argv)])
    assert code == 0
    assert "open file://" in output.getvalue()


@pytest.fixture(scope="module")
def sample_site(sample_results, tmp_path_factory):
    site = tmp_path_factory.mktemp("sample_report") / "site"
    _report("--out", sample_results, "-o", site)
    return site


@pytest.fixture(scope="module")
def walk_site(walk_results, tmp_path_factory):
    site = tmp_path_factory.mktemp("walk_report") / "site"
    _report("--out", walk_results, "-o", site, "--players", "2")
    return site


def _library(site):
    text = (site / "data" / "library.js").read_text()
    return json.loads(text[len("WTSJ.library("):text.rindex(");")])


def _url(site, page="index.html", query=""):
    return (site / page).as_uri() + query


def _only_local(urls):
    return [u for u in urls if not u.startswith("file://")]


@pytest.mark.parametrize("which", ["sample", "walks"])
def test_every_page_opens_from_file_with_no_console_error_and_no_network(browser, sample_site, walk_site, which):
    site = sample_site if which == "sample" else walk_site
    library = _library(site)
    pages = [_url(site), _url(site, "seq.html", "?s=0")]
    pages += [_url(site, "pair.html", f"?a={a}&b={b}") for a, b in zip(library["pairs"]["a"], library["pairs"]["b"])]
    assert len(pages) >= 3
    for url in pages:
        open_page(browser, url)
        assert console_problems(browser) == [], url
        urls = requested_urls(browser)
        assert urls and _only_local(urls) == [], url


def test_a_click_on_a_map_cell_opens_that_pair(browser, walk_site):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    library = _library(walk_site)
    pairs = library["pairs"]
    k = int(np.argmax(pairs["connections"]))
    a, b = pairs["a"][k], pairs["b"][k]
    open_page(browser, _url(walk_site))
    canvas = browser.find_element(By.ID, "library-map")
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'});", canvas)
    cell = browser.execute_script(f"return WTSJ.mapCell({b}, {a});")  # row b, column a: the mirror cell
    width, height = canvas.size["width"], canvas.size["height"]
    ActionChains(browser).move_to_element_with_offset(canvas, cell["x"] - width / 2, cell["y"] - height / 2).perform()
    tip = browser.find_element(By.ID, "map-tip").text
    lens = browser.execute_script("const c = document.getElementById('map-lens'); "
                                  "return [...c.getContext('2d').getImageData(0, 0, c.width, c.height).data];")
    assert len(set(lens)) > 3  # the enlarged cells around the pointer are drawn
    ids = [s["id"] for s in library["sequences"]]
    assert ids[a] in tip and ids[b] in tip and f"{pairs['connections'][k]} connections" in tip
    ActionChains(browser).click().perform()
    time.sleep(0.2)
    assert browser.current_url.endswith(f"pair.html?a={a}&b={b}")
    open_page(browser, browser.current_url)
    assert browser.find_element(By.ID, "heading").text == f"{ids[a]} × {ids[b]}"


@pytest.mark.parametrize("which", ["sample", "walks"])
def test_the_sequence_page_rows_equal_wtsj_query(browser, cli, sample_results, walk_results, sample_site, walk_site,
                                                 which):
    out, site = (sample_results, sample_site) if which == "sample" else (walk_results, walk_site)
    library = _library(site)
    checked = []
    for sequence in library["sequences"]:
        code, text, err = cli("query", sequence["id"], "--out", out, "--format", "json")
        assert code == 0, err
        expected = json.loads(text)
        open_page(browser, _url(site, "seq.html", f"?s={sequence['index']}"))
        assert browser.execute_script("return WTSJ.rows();") == expected
        shown = browser.execute_script(
            "return [...document.querySelectorAll('#connections tbody tr')].map(r => [...r.cells].map(c => c.textContent));")
        assert [(r[0], r[1], r[2], r[5], r[6], r[8]) for r in shown] == [
            (e["seq"], f"[{e['query_start']}:{e['query_end']}]", f"[{e['seq_start']}:{e['seq_end']}]",
             f"[{e['query_file_start']}:{e['query_file_end']}]", f"[{e['seq_file_start']}:{e['seq_file_end']}]",
             str(e["score"])) for e in expected[:1000]]
        checked += expected
    assert checked
    if which == "walks":  # 30 fps files at 120 fps: the file frames are not the library frames
        assert any(e["query_file_end"] != e["query_end"] for e in checked)


def test_the_sequence_table_sorts_and_filters(browser, walk_site):
    from selenium.webdriver.common.by import By

    library = _library(walk_site)
    open_page(browser, _url(walk_site, "seq.html", "?s=0"))
    rows = browser.execute_script("return WTSJ.rows();")
    header = [c for c in browser.find_elements(By.CSS_SELECTOR, "#connections thead th") if c.text == "score"][0]
    header.click()
    header = [c for c in browser.find_elements(By.CSS_SELECTOR, "#connections thead th") if c.text.startswith("score")][0]
    header.click()  # twice: descending
    visible = browser.execute_script("return WTSJ.visibleRows();")
    assert [r["score"] for r in visible] == sorted((r["score"] for r in rows), reverse=True)
    other = library["sequences"][library["pairs"]["b"][0]]["id"]
    browser.find_element(By.ID, "row-filter").send_keys(other)
    browser.find_element(By.ID, "only-representatives").click()
    visible = browser.execute_script("return WTSJ.visibleRows();")
    assert visible and sorted(map(json.dumps, visible)) == sorted(
        json.dumps(r) for r in rows if other in r["seq"] and r["representative"])


def test_the_search_box_opens_a_sequence_by_its_id(browser, walk_site):
    from selenium.webdriver.common.by import By

    library = _library(walk_site)
    target = library["sequences"][-1]
    open_page(browser, _url(walk_site))
    browser.find_element(By.ID, "search-box").send_keys(target["id"])
    browser.find_element(By.CSS_SELECTOR, "#search button").click()
    time.sleep(0.2)
    assert browser.current_url.endswith(f"seq.html?s={target['index']}")
    open_page(browser, _url(walk_site))
    browser.find_element(By.ID, "search-box").send_keys("no-such-take")
    browser.find_element(By.CSS_SELECTOR, "#search button").click()
    assert "no sequence" in browser.find_element(By.ID, "search-message").text


def _canvas_pixels(browser, k):
    return browser.execute_script(f"return document.querySelectorAll('canvas.stick-figure')[{k}].toDataURL();")


def _first_player_pair(site):
    library = _library(site)
    key = next(k for k, players in library["featured"].items() if players)
    a, b = map(int, key.split("-"))
    return library, key, a, b


def test_the_player_animates(browser, walk_site):
    from selenium.webdriver.common.by import By

    _, key, a, b = _first_player_pair(walk_site)
    open_page(browser, _url(walk_site, "pair.html", f"?a={a}&b={b}"))
    before = _canvas_pixels(browser, 0)
    assert browser.execute_script("return WTSJ.players[0].state().index;") == 0
    browser.find_elements(By.CSS_SELECTOR, ".player button.play")[0].click()
    time.sleep(0.8)
    state = browser.execute_script("return WTSJ.players[0].state();")
    assert state["playing"] and state["index"] > 0
    assert _canvas_pixels(browser, 0) != before
    browser.find_elements(By.CSS_SELECTOR, ".player button.play")[0].click()  # pause
    paused = browser.execute_script("return WTSJ.players[0].state().index;")
    time.sleep(0.3)
    assert browser.execute_script("return WTSJ.players[0].state().index;") == paused


def _scrub_to_seam(browser, k):
    """Drag the scrub bar's value to the seam's frame, as a user's input event does."""
    seam_index = browser.execute_script(f"return WTSJ.players[{k}].seamIndex;")
    browser.execute_script(
        f"const bar = document.querySelectorAll('.player input[type=range]')[{k}];"
        f"bar.value = '{seam_index}'; bar.dispatchEvent(new Event('input'));")
    return browser.execute_script(f"return WTSJ.players[{k}].state();")


def test_scrubbing_to_the_seam_shows_the_splice_file_joints_bvh(browser, walk_site):
    _, key, a, b = _first_player_pair(walk_site)
    data = _featured(walk_site, key)
    open_page(browser, _url(walk_site, "pair.html", f"?a={a}&b={b}"))
    for k, splice in enumerate(data["splices"]):
        state = _scrub_to_seam(browser, k)
        assert state["frame"] == splice["seam"] and state["part"] == "A"
        path = walk_site / "pairs" / key / splice["file"]
        truth = bvhio_world_positions(path, [splice["seam"]])  # the downloadable file, read independently
        shown = dict(zip(state["names"], np.asarray(state["positions"])))
        common = [name for name in truth if name in shown]
        assert len(common) >= 20
        for name in common:
            np.testing.assert_allclose(shown[name], truth[name][0], atol=2e-3, err_msg=name)


def test_scrubbing_to_the_seam_shows_the_splice_file_joints_amc(browser, sample_site):
    from wtsj_core.mocap import read_amc, read_asf

    _, key, a, b = _first_player_pair(sample_site)
    data = _featured(sample_site, key)
    open_page(browser, _url(sample_site, "pair.html", f"?a={a}&b={b}"))
    assert len(data["splices"]) == 3  # the three bundles of 02_01 x 02_02
    for k, splice in enumerate(data["splices"]):
        state = _scrub_to_seam(browser, k)
        assert state["frame"] == splice["seam"]
        folder = sample_site / "pairs" / key
        motion = read_amc(folder / splice["file"], read_asf(folder / splice["skeleton"]))
        np.testing.assert_allclose(np.asarray(state["positions"]), motion.positions[splice["seam"]], atol=2e-3)


def _featured(site, key):
    text = (site / "pairs" / key / "pair.js").read_text()
    return json.loads(text[len("WTSJ.featured("):text.rindex(");")])


def test_screenshots_of_each_kind_of_page(browser, sample_site, walk_site):
    _, key, a, b = _first_player_pair(sample_site)
    written = []
    for name, url in (("index", _url(walk_site)), ("sequence", _url(walk_site, "seq.html", "?s=0")),
                      ("pair", _url(sample_site, "pair.html", f"?a={a}&b={b}"))):
        open_page(browser, url)
        written.append(screenshot(browser, name))
    for path in written:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_a_pair_whose_file_is_gone_gets_its_page_with_the_reason_instead_of_players(browser, spark, tmp_path):
    import shutil

    from jobs.pipeline.run import run_all_pairs
    from jobs.report.site import build_report
    from selenium.webdriver.common.by import By

    from .mocap_helpers import SAMPLE
    from .spark_helpers import job_config

    library = tmp_path / "library" / "02"
    library.mkdir(parents=True)
    for name in ("02.asf", "02_01.amc", "02_02.amc"):
        shutil.copy(SAMPLE / "subjects" / "02" / name, library / name)
    out = tmp_path / "out"
    assert run_all_pairs(spark, job_config(tmp_path / "library", out)).connections > 0
    (library / "02_02.amc").unlink()  # after the run: the splice cannot read it any more
    summary = build_report(out, tmp_path / "site")
    assert summary.players == 0 and len(summary.problems) == 3
    assert all("02_02.amc is gone" in problem for problem in summary.problems)
    open_page(browser, _url(tmp_path / "site", "pair.html", "?a=0&b=1"))
    assert console_problems(browser) == []
    shown = [p.text for p in browser.find_elements(By.CSS_SELECTOR, "#players .error")]
    assert len(shown) == 3 and all("is gone" in text for text in shown)
    assert browser.find_element(By.ID, "matrix-picture").get_attribute("naturalWidth") != "0"


def test_a_library_without_connections_gets_a_report_that_says_so(browser, spark, tmp_path):
    import shutil

    from jobs.pipeline.run import run_all_pairs
    from jobs.report.site import build_report
    from selenium.webdriver.common.by import By

    from .mocap_helpers import SAMPLE
    from .spark_helpers import job_config

    library = tmp_path / "library" / "02"
    library.mkdir(parents=True)
    for name in ("02.asf", "02_01.amc", "02_03.amc"):  # a walk and a run that do not connect
        shutil.copy(SAMPLE / "subjects" / "02" / name, library / name)
    out = tmp_path / "out"
    assert run_all_pairs(spark, job_config(tmp_path / "library", out)).connections == 0
    summary = build_report(out, tmp_path / "site")
    assert (summary.pairs, summary.connections, summary.featured) == (0, 0, ())
    for page, query in (("index.html", ""), ("seq.html", "?s=0"), ("seq.html", "?s=1")):
        open_page(browser, _url(tmp_path / "site", page, query))
        assert console_problems(browser) == [], page
    assert browser.find_element(By.ID, "row-count").text.startswith("0 of 0 connections")
    open_page(browser, _url(tmp_path / "site"))
    assert browser.find_element(By.ID, "heading").text == "Library: 2 sequences, 0 connectable pairs"


def test_on_a_map_of_one_pixel_cells_the_pointer_names_the_cell_under_it(browser, walk_site, tmp_path):
    """900 sequences: a cell per CSS pixel, so a pixel's error (the canvas border) names a neighbour."""
    import shutil

    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    site = tmp_path / "site"
    shutil.copytree(walk_site, site)
    library = _library(walk_site)
    n = 900
    rng = np.random.default_rng(0)
    order = rng.permutation(n).tolist()
    library["sequences"] = [{**library["sequences"][0], "index": k, "id": f"take_{k:03d}"} for k in range(n)]
    probes = [(450, 10), (10, 450), (897, 2), (2, 897), (123, 456), (600, 601)]  # (row, column) on the map
    pairs = sorted({tuple(sorted((order[r], order[c]))) for r, c in probes})
    library["pairs"] = {"a": [a for a, _ in pairs], "b": [b for _, b in pairs], "connections": [7] * len(pairs),
                        "families": [2] * len(pairs), "score": [90] * len(pairs)}
    library["order"], library["featured"] = order, {}
    (site / "data" / "library.js").write_text(f"WTSJ.library({json.dumps(library)});\n")
    browser.set_window_size(1300, 1300)  # the whole map in view: pointer offsets are from its in-view centre
    try:
        open_page(browser, _url(site))
        canvas = browser.find_element(By.ID, "library-map")
        browser.execute_script("arguments[0].scrollIntoView({block: 'start'});", canvas)
        assert browser.execute_script("return arguments[0].clientWidth;", canvas) == n
        border = browser.execute_script("return arguments[0].clientLeft;", canvas)
        half = canvas.size["width"] // 2
        browser.execute_script("arguments[0].addEventListener('mousemove', e => { window.lastPointer = "
                               "[e.clientX, e.clientY]; }, true);", canvas)
        for row, col in probes:
            ActionChains(browser).move_to_element_with_offset(canvas, border + col - half, border + row - half).perform()
            # The cell under the pointer, from where the event says the pointer is and the canvas's geometry.
            x, y, left, top = browser.execute_script(
                "const r = arguments[0].getBoundingClientRect(); return [...window.lastPointer, "
                "r.left + arguments[0].clientLeft, r.top + arguments[0].clientTop];", canvas)
            at_row, at_col = int(np.floor(y - top)), int(np.floor(x - left))
            assert abs(at_row - row) <= 1 and abs(at_col - col) <= 1
            tip = browser.find_element(By.ID, "map-tip").text
            assert tip.startswith(f"take_{order[at_row]:03d} × take_{order[at_col]:03d}:"), (at_row, at_col, tip)
    finally:
        browser.set_window_size(1300, 1000)
