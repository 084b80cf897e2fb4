"""`roughtrac report`: a self-contained page whose plots really render (headless Chromium)."""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")
from roughtrac_ros.cli import main
from roughtrac_ros.model import Tyre

BAGS = Path(__file__).resolve().parents[1] / "bags"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "sine.html"
    assert main(["report", str(BAGS / "sine_34kPa_3mps"), "-o", str(out)]) == 0
    return out


def test_page_is_self_contained_with_four_plots(page):
    text = page.read_text()
    assert not re.search(r'(src|href)="(?!data:)', text)  # nothing fetched from anywhere
    images = re.findall(r'<img data-plot="(\w+)" alt="[^"]*" src="data:image/png;base64,([^"]+)"', text)
    assert [name for name, _ in images] == ["psd", "eta", "advice", "resonance"]
    for _, data in images:
        png = base64.b64decode(data)
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert "What to change" in text
    # The sine's resonance band: V/λ = f_n ± 15 % at the last window's pressure (34.5 kPa and its gauge's noise).
    low, high = (float(v) for v in re.search(r"(\d+\.\d+)–(\d+\.\d+) m/s", text).groups())
    fn = float(Tyre().at(34.5e3).natural_frequency)
    assert (low + high) / 2 == pytest.approx(0.8 * fn, rel=0.01) and high / low == pytest.approx(1.15 / 0.85, rel=0.01)


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium: apt-get install chromium (CI's .ci/run does)")
def test_page_renders_in_headless_chromium(page, tmp_path):
    profile = ["--user-data-dir=" + str(tmp_path / "profile")]
    dom = subprocess.run([CHROMIUM, *FLAGS, *profile, "--virtual-time-budget=5000", "--dump-dom", page.as_uri()],
                         capture_output=True, text=True, timeout=120).stdout
    assert 'data-plots-rendered="4"' in dom  # every <img> decoded with a real width
    shot = tmp_path / "shot.png"
    subprocess.run([CHROMIUM, *FLAGS, *profile, "--window-size=1100,2600", f"--screenshot={shot}", page.as_uri()],
                   capture_output=True, timeout=120)
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)[..., :3]
    ink = np.mean(pixels < 0.9, axis=2) > 0  # anything not near white
    rows_with_ink = np.mean(ink, axis=1) > 0.02
    assert ink.mean() > 0.05
    # the four figures stack down the page: ink in each quarter below the summary
    quarters = np.array_split(rows_with_ink[300:2300], 4)
    assert all(q.mean() > 0.3 for q in quarters), [round(q.mean(), 2) for q in quarters]


def test_report_of_a_bad_bag_is_one_line(tmp_path, capsys):
    assert main(["report", str(tmp_path / "missing"), "-o", str(tmp_path / "r.html")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "does not exist" in err and not (tmp_path / "r.html").exists()


def test_report_marks_the_invalid_windows(page, tmp_path):
    """Each window's verdict is in the table, the invalid ones counted in the alert, as replay finds them."""
    from roughtrac_ros.bag.replay import replay_offline
    from roughtrac_ros.graph.config import defaults

    for bag, html_page in (("sine_34kPa_3mps", page), ("rough2_310kPa_3mps", None)):
        if html_page is None:
            html_page = tmp_path / "rough2.html"
            assert main(["report", str(BAGS / bag), "-o", str(html_page)]) == 0
        text = html_page.read_text()
        result = replay_offline(BAGS / bag, None, defaults())
        summary = result.summary()
        verdicts = re.findall(r'<tr class="(\w+)" data-verdict="(\w+)">', text)
        assert [v for _, v in verdicts] == [["ok", "caution", "invalid"][int(e.state.header.validity)]
                                            for e in result.estimates]
        invalid = summary["validity"]["invalid"]
        assert invalid > 0  # both runs hop in some windows
        assert f'data-invalid-windows="{invalid}"' in text and "not to be trusted" in text
        assert f"{invalid} invalid windows" in text
    assert "none valid" in text  # on rough2 at 310.3 kPa nothing is advised


def test_the_advice_curve_is_invalid_wherever_the_advice_found_no_valid_point():
    """On rough2 at 310 kPa the advice skips all 84 of its points; the plot drew the curve solid
    (its verdict left out the window's band share and periodic load)."""
    from roughtrac_ros.bag.replay import replay_offline
    from roughtrac_ros.graph.config import defaults
    from roughtrac_ros.graph.tyre import TyreConfig
    from roughtrac_ros.report import _last_road, advice_curves

    result = replay_offline(Path(__file__).resolve().parents[1] / "bags" / "rough2_310kPa_3mps", None, defaults())
    last, road, band = _last_road(result)
    assert last.advice.field("invalid_points") == 84
    for _, _, eta, bad in advice_curves(last, road, band, TyreConfig.build(defaults())):
        assert bad.all() and np.isfinite(eta).all()
