"""The arm as drawn: model.shape ends where model.points puts the tips; animations have their frames."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import appell

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("example", ["yuksel1997_fig2", "korayem2017_two_link", "two_link_rp"])
def test_shape_ends_at_the_models_collars_and_deformed_tips(example):
    """Sliding EB beams with flexible tails and stiffening, Timoshenko links, rigid links: mid-motion."""
    model = appell.build(EXAMPLES / f"{example}.toml")
    r = appell.simulate(model, (0.0, 0.2), method="dopri5", samples=21)
    for k in (10, 20):
        shape = model.shape(r.t[k], r.x[k], n=15)
        pts = model.points(r.t[k], r.x[k])
        for link in model.spec.links:
            front = shape[f"{link.name}.front"]
            assert front.shape == (15, 3)
            assert np.max(np.abs(front[0] - pts[f"{link.name}.collar"])) < 1e-14
            assert np.max(np.abs(front[-1] - pts[f"{link.name}.tip"])) < 1e-12, link.name
            if link.tail == "flexible":  # the tail's end carries the tail's tip deflections
                frames = model._c.frames(r.t[k], r.x[k], model.prescribed(r.t[k]), model.params())
                i = [lk.name for lk in model.spec.links].index(link.name)
                o, R = frames[i, :3], frames[i, 3:].reshape(3, 3)
                local = R.T @ (shape[f"{link.name}.tail"][-1] - o)
                assert abs(-local[1] - pts[f"{link.name}.tail_tip_v"]) < 1e-12
                assert abs(local[2] - pts[f"{link.name}.tail_tip_w"]) < 1e-12
    # exaggeration scales the deflection, not the collar
    k = 20
    plain, big = model.shape(r.t[k], r.x[k]), model.shape(r.t[k], r.x[k], exaggerate=10.0)
    for name in plain:
        assert np.allclose(plain[name][0], big[name][0])


def test_a_gif_has_its_frames(tmp_path):
    from PIL import Image

    model = appell.build(EXAMPLES / "yuksel1997_fig2.toml")
    r = appell.simulate(model, (0.0, 0.2), method="dopri5", samples=41)
    path = r.animate(tmp_path / "arm.gif", frames=12, exaggerate=10.0)
    with Image.open(path) as im:
        assert im.n_frames == 12 and im.size[0] > 100
    with pytest.raises(appell.AppellError, match=".gif, .mp4 or .html"):
        r.animate(tmp_path / "arm.png")


CHROMIUM = next((p for p in ("/usr/bin/chromium", "/usr/bin/chromium-browser") if os.path.exists(p)),
                None) or shutil.which("chromium")


def test_the_html_animation_loads_and_plays_in_headless_chromium(tmp_path):
    pytest.importorskip("plotly")
    playwright = pytest.importorskip("playwright.sync_api")
    if CHROMIUM is None:  # .ci/run installs it from Debian's packages
        pytest.skip("no Chromium (apt install chromium)")
    model = appell.build(EXAMPLES / "two_link_rp.toml")
    r = appell.simulate(model, (0.0, 0.5), method="dopri5", samples=26)
    path = r.animate(tmp_path / "arm.html", frames=10)
    errors = []
    with playwright.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page()
        page.on("console", lambda msg: errors.append(msg.text) if msg.type == "error" else None)
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(path.as_uri())
        page.wait_for_selector(".plotly", timeout=30000)
        frames = page.evaluate("document.querySelector('.js-plotly-plot')._transitionData._frames.length")
        page.click("text=play")
        page.wait_for_timeout(1500)
        title = page.evaluate("document.querySelector('.js-plotly-plot').layout.title.text")
        browser.close()
    assert frames == 10 and "t = " in title and not errors, (frames, title, errors)
