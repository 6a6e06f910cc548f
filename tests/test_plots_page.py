"""`dvc plots`: every curve titled, labelled with units and drawn one line per seed; the offline
page (vega, vega-lite and vega-embed inlined in .dvc/plots/offline.html) renders in a real
browser with the network cut off."""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import threading
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pandas as pd
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
TEMPLATES = ROOT / ".dvc" / "plots"
PAGE = TEMPLATES / "offline.html"
CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", "--no-first-run"]


def _plot_entries():
    """(stage, path with ${key} and ${paths.*} as written, its properties) of every stage plot."""
    for name, st in yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"].items():
        for item in st.get("do", st).get("plots", []):
            path, props = next(iter(item.items())) if isinstance(item, dict) else (item, {})
            yield name, path, props or {}


@functools.lru_cache(maxsize=1)
def _paths() -> dict:
    return yaml.safe_load((ROOT / "params.yaml").read_text())["paths"]


def _resolve(path: str, key: str | None) -> Path:
    paths = _paths()
    out = re.sub(r"\$\{paths\.([a-z_]+)\}", lambda m: paths[m.group(1)], path)
    return ROOT / (out.replace("${key}", key) if key else out)


def test_every_curve_is_titled_labelled_and_drawn_per_seed():
    arms = list(yaml.safe_load((ROOT / "params.yaml").read_text())["arms"])
    curves = [(n, p, props) for n, p, props in _plot_entries() if _resolve(p, "x").suffix == ".csv"]
    assert {n for n, *_ in curves} >= {"qlearn", "train_ann", "retrain_ann", "ann_only", "train_dqn", "train_baseline",
                                       "report"}
    for name, path, props in curves:
        where = f"dvc.yaml {name}: {path}"
        assert props.get("template") in {"seeds", "methods"}, where
        assert props.get("title") and props.get("x_label") and props.get("y_label"), where
        assert re.search(r"\(.+\)|episode|steps|epoch", props["x_label"] + props["y_label"]), where  # units or a count
        if "${key}" in path and name == "train_baseline":
            continue  # none by default (experiment=baselines)
        for arm in (arms if "${key}" in path else [None]):
            data = pd.read_csv(_resolve(path, arm), nrows=5)
            group = "seed" if props["template"] == "seeds" else "method"
            assert {props["x"], props["y"], group} <= set(data.columns), f"{where} ({arm}): {list(data.columns)}"
    plotted = {_resolve(p, a) for _, p, _ in curves for a in (arms if "${key}" in p else [None])}
    for path in sorted(f for f in plotted if f.is_file()):
        assert sum(1 for _ in path.open()) < 5000, f"{path}: a plot of over 5,000 rows (thin it)"


def test_the_templates_colour_by_seed_or_method_and_dash_by_revision():
    for name, group in (("seeds", "seed"), ("methods", "method")):
        spec = json.loads((TEMPLATES / f"{name}.json").read_text())
        enc = spec.get("encoding") or spec["spec"]["encoding"]
        assert enc["color"]["field"] == group and enc["strokeDash"]["field"] == "rev"  # dvc plots diff: one dash per rev
        for anchor in ("<DVC_METRIC_DATA>", "<DVC_METRIC_TITLE>", "<DVC_METRIC_X_LABEL>", "<DVC_METRIC_Y_LABEL>"):
            assert anchor in json.dumps(spec), (name, anchor)


def _pins():
    spec = importlib.util.spec_from_file_location("offline_plots_page", ROOT / "scripts" / "offline_plots_page.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.PINS


def test_the_offline_page_inlines_the_pinned_builds_and_loads_nothing():
    page = PAGE.read_text()
    marks = re.findall(r"<!-- qann-pipeline offline plots page: (\S+) (\S+) (\S+) sha256 ([0-9a-f]{64}) -->\n<script>\n",
                       page)
    assert [(m[0], m[1], m[2]) for m in marks] == [(n, v, f) for n, v, _, f in _pins()]
    for name, _, _, sha in marks:
        start = page.index(f"sha256 {sha} -->\n<script>\n") + len(f"sha256 {sha} -->\n<script>\n")
        js = page[start:page.index("\n</script>", start)]
        assert hashlib.sha256(js.encode()).hexdigest() == sha, f"{PAGE}: the inlined {name} is not the pinned build"
    assert "<script src" not in page and page.count("{plot_divs}") == 1 and "{scripts}" not in page
    assert re.search(r"^\s*html_template\s*=\s*plots/offline\.html\s*$", (ROOT / ".dvc" / "config").read_text(), re.M)


def _browser():
    """playwright's sync API and Debian's chromium, or a skip (a failure under QANN_REQUIRE_BROWSER=1,
    as .ci/run sets it once it has installed both)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    if sync_playwright is None or not Path(CHROMIUM).is_file():
        why = "needs playwright (pip install -e '.[browser]') and Debian's chromium (scripts/chromium.sh)"
        if os.environ.get("QANN_REQUIRE_BROWSER") == "1":
            pytest.fail(why)
        pytest.skip(why)
    return sync_playwright


@pytest.mark.browser
def test_dvc_plots_show_renders_offline_in_chromium(tmp_path):
    """`dvc plots show` with our template, served on localhost to a headless chromium that may
    reach nothing else: every vega plot draws (an SVG or a canvas in its div), every image loads,
    no console error; a screenshot goes to logs/plots-page.png."""
    sync_playwright = _browser()
    out = tmp_path / "plots"
    dvc = shutil.which("dvc", path=str(Path(sys.executable).parent)) or "dvc"
    subprocess.run([dvc, "plots", "show", "-o", str(out)], cwd=ROOT, check=True, capture_output=True, text=True)
    html = (out / "index.html").read_text()
    ids = re.findall(r"vegaEmbed\('#([^']+)'", html)
    figures = _resolve("${paths.figures}", None)
    n_figures = sum(1 for _ in figures.rglob("*.png"))
    assert len(ids) >= 7 and n_figures >= 1 and "<script src" not in html
    server = ThreadingHTTPServer(("127.0.0.1", 0), partial(SimpleHTTPRequestHandler, directory=str(out)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    url = f"http://127.0.0.1:{server.server_address[1]}/index.html"
    errors, outside = [], []
    try:
        with sync_playwright() as p:
            ctx = p.chromium.launch_persistent_context(str(tmp_path / "profile"), executable_path=CHROMIUM,
                                                       headless=True, args=FLAGS, viewport={"width": 1400, "height": 900})
            page = ctx.new_page()
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))

            def only_localhost(route):
                if route.request.url.startswith(f"http://127.0.0.1:{server.server_address[1]}/"):
                    return route.continue_()
                outside.append(route.request.url)
                return route.abort()

            page.route("**/*", only_localhost)
            page.goto(url, wait_until="load")
            page.wait_for_function(
                "ids => ids.every(id => { const d = document.getElementById(id);"
                " return d && d.querySelector('svg, canvas'); })", arg=ids, timeout=60_000)
            drawn = page.evaluate("ids => ids.filter(id => document.getElementById(id).querySelector('svg, canvas'))"
                                  ".length", ids)
            images = page.evaluate("document.images.length")
            loaded = page.evaluate("[...document.images].filter(i => i.complete && i.naturalWidth > 0).length")
            shot = ROOT / "logs" / "plots-page.png"
            shot.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(shot), full_page=True)
            ctx.close()
    finally:
        server.shutdown()
    assert drawn == len(ids) and images == loaded == n_figures, (drawn, len(ids), images, loaded, n_figures)
    assert not errors, errors
    assert not outside, f"the page asked the network for {outside}"
