"""report.html opens in a real browser with every figure present and loaded.

Chromium (Debian's ``chromium`` package; `.ci/run` installs it) renders a copy of the report
with a probe script appended; the probe writes each image's ``naturalWidth`` into the DOM,
which ``--dump-dom`` prints once the page has loaded.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest
from ilcrot.experiments.report import Comparison, write_report

_BROWSER = next((b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)

PROBE = """<script>
window.addEventListener("load", function () {
  var out = [];
  document.querySelectorAll("figure").forEach(function (f) {
    var img = f.querySelector("img");
    out.push({id: f.id, loaded: !!img && img.complete && img.naturalWidth > 0, width: img ? img.naturalWidth : 0,
              caption: (f.querySelector(".caption") || {}).textContent || ""});
  });
  var pre = document.createElement("pre");
  pre.id = "probe";
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""


def _png(path: Path, label: str) -> Path:
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1], [1, 0], label=label)
    fig.savefig(path)
    plt.close(fig)
    return path


def _render(page: Path, tmp_path: Path) -> list[dict[str, object]]:
    assert _BROWSER is not None
    probe = tmp_path / "probed.html"
    probe.write_text(page.read_text(encoding="utf-8").replace("</body>", PROBE + "</body>"), encoding="utf-8")
    done = subprocess.run(
        [_BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", f"--user-data-dir={tmp_path / 'profile'}",
         "--virtual-time-budget=10000", "--dump-dom", probe.as_uri()],
        capture_output=True, text=True, timeout=120, check=False,
    )
    m = re.search(r'<pre id="probe">(.*?)</pre>', done.stdout, re.DOTALL)
    assert m, f"no probe output; chromium said: {done.stderr[-2000:]}"
    return list(json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&").replace("&lt;", "<").replace("&gt;", ">")))


@pytest.mark.skipif(_BROWSER is None, reason="no chromium here (apt-get install -y chromium; .ci/run installs it)")
def test_every_figure_of_report_html_is_present_and_loaded_in_a_browser(tmp_path: Path) -> None:
    names = ["fig7_rms_per_iteration.png", "fig5_tip_paths.png", "budget.png", "fig9_dynamic_ilc.png",
             "fig6_tool_in_volume.png", "fig8_fast_trajectory.png"]
    figures = [(f"figure {n}", _png(tmp_path / n, n)) for n in names]
    _, page = write_report(tmp_path / "out", title="ilcrot demo", figures=figures,
                           comparisons=[Comparison("RMS after 4 iterations", "~25 µm", 7.5, "µm", target=30.0)])
    seen = _render(page, tmp_path)
    assert [f["id"] for f in seen] == ["fig5_tip_paths", "fig6_tool_in_volume", "fig7_rms_per_iteration",
                                       "fig8_fast_trajectory", "fig9_dynamic_ilc", "budget"]  # the paper's order
    assert all(f["loaded"] and int(str(f["width"])) > 0 for f in seen), seen
    assert all(str(f["caption"]).strip() for f in seen), seen  # each says what to see
