"""The HTML report opened in a real headless browser (Debian's chromium): its tables and
images render, no image is broken, and the KPI values are on the page.

The browser is driven over the DevTools protocol on a pipe (``--remote-debugging-pipe``:
JSON messages on file descriptors 3 and 4), so nothing but the standard library is needed
and no port is opened. Skipped, with the reason, where no chromium is installed (CI installs
it: .ci/run).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "examples" / "etrailer_paper_hill.toml"
BROWSERS = ("chromium", "chromium-browser", "google-chrome")


def _browser() -> str | None:
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


BROWSER = _browser()
pytestmark = pytest.mark.skipif(BROWSER is None, reason="no headless browser (chromium) on "
                                "this machine: apt-get install chromium (.ci/run does)")

PAGE_CHECK = """
new Promise(resolve => {
  const done = () => resolve(JSON.stringify({
    images: [...document.images].map(i => ({alt: i.alt, complete: i.complete,
                                            width: i.naturalWidth, height: i.naturalHeight})),
    tables: [...document.querySelectorAll("table")].map(t => ({
      cls: t.className, rows: t.rows.length,
      cells: [...t.querySelectorAll("td")].map(td => td.textContent.trim()),
      heads: [...t.querySelectorAll("th")].map(th => th.textContent.trim())})),
    text: document.body.innerText,
    requests: performance.getEntriesByType("resource").map(r => r.name)}));
  if (document.readyState === "complete") done(); else addEventListener("load", done);
})
"""


class DevTools:
    """A headless chromium driven over the DevTools protocol on a pipe."""

    def __init__(self, browser: str, profile: Path):
        r3, self._w3 = os.pipe()      # commands: our end writes, the browser reads fd 3
        self._r4, w4 = os.pipe()      # answers: the browser writes fd 4
        args = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", f"--user-data-dir={profile}", "--remote-debugging-pipe",
                "about:blank"]

        def child_fds():          # the pipe's ends onto fds 3 and 4 (copies first: an end
            a, b = os.dup(r3), os.dup(w4)      # may itself sit on 3 or 4)
            os.dup2(a, 3)
            os.dup2(b, 4)

        # pass_fds keeps 3 and 4 open past the closing of the others (after preexec_fn)
        self.proc = subprocess.Popen(args, stdin=subprocess.DEVNULL,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                     pass_fds=(3, 4, r3, w4), preexec_fn=child_fds)
        os.close(r3)
        os.close(w4)
        self._buf = b""
        self._id = 0

    def call(self, method: str, session: str | None = None, **params) -> dict:
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        os.write(self._w3, json.dumps(msg).encode() + b"\0")
        while True:
            while b"\0" not in self._buf:
                chunk = os.read(self._r4, 1 << 16)
                if not chunk:
                    raise RuntimeError("the browser closed the DevTools pipe")
                self._buf += chunk
            raw, self._buf = self._buf.split(b"\0", 1)
            reply = json.loads(raw)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]

    def open(self, url: str) -> str:
        """Open ``url`` in a new page; return the page's session."""
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        self.call("Page.enable", session)
        self.call("Page.navigate", session, url=url)
        return session

    def evaluate(self, session: str, expression: str):
        res = self.call("Runtime.evaluate", session, expression=expression,
                        awaitPromise=True, returnByValue=True)
        if "exceptionDetails" in res:
            raise RuntimeError(res["exceptionDetails"])
        return res["result"]["value"]

    def close(self):
        try:
            self.call("Browser.close")
        except (RuntimeError, OSError):
            pass
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._w3)
        os.close(self._r4)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    dt = DevTools(BROWSER, tmp_path_factory.mktemp("chromium-profile"))
    yield dt
    dt.close()


def _render(browser, report: Path) -> dict:
    session = browser.open(report.resolve().as_uri())
    return json.loads(browser.evaluate(session, PAGE_CHECK))


def _run_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hatsim.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def run_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    p = _run_cli("run", EXAMPLE, "--out", out, "--json")
    assert p.returncode == 0, p.stderr
    return out, json.loads(p.stdout)


def _assert_images_render(page: dict, names: list[str]) -> None:
    assert len(page["images"]) == len(names)
    for img in page["images"]:
        assert img["complete"] and img["width"] > 100 and img["height"] > 100, img


def test_run_report_renders_tables_images_and_kpis(browser, run_report):
    from hatsim.report.html import fmt

    out, kpis = run_report
    page = _render(browser, out / "report.html")
    # every figure embedded and decoded by the browser (a broken image has naturalWidth 0)
    _assert_images_render(page, ["speed", "elevation", "power", "soc", "fuel", "axle_loads"])
    # nothing fetched from anywhere: the report is one file
    assert page["requests"] == []
    tables = {t["cls"]: t for t in page["tables"]}
    summary = tables["kpis summary"]
    assert "fuel [L/100km]" in summary["heads"]
    for key in ("distance_km", "fuel_l_per_100km", "peak_em_power_kw", "soc_end"):
        assert fmt(kpis[key]) in summary["cells"], key
    # the KPI values as kpis.json has them, printed by the report's formatter (a reader's
    # own rounding of 569.4189 to 5 digits, 569.42, is not a substring of its 569.419)
    assert fmt(kpis["fuel_l_per_100km"]) in page["text"]
    assert fmt(kpis["trip_time_s"]) in page["text"]
    # the scenario echoed back and its checksum
    import hashlib

    digest = hashlib.sha256(EXAMPLE.read_bytes()).hexdigest()
    assert digest in tables["inputs"]["cells"][1] or digest in page["text"]
    assert "[strategy]" in page["text"] and "hatsim 0." in page["text"]


def test_report_escapes_what_it_echoes(browser, tmp_path):
    """A scenario's text with markup shows as text: no element is injected."""
    sc = tmp_path / "s.toml"
    sc.write_text('name = "<img src=x onerror=alert(1)> & co"\n'
                  '[route]\nkind = "paper"\nflat_lengths_m = 200\nramp_length_m = 400\n'
                  '[truck]\npreset = "generic_40t"\n')
    out = tmp_path / "out"
    p = _run_cli("run", sc, "--out", out)
    assert p.returncode == 0, p.stderr
    page = _render(browser, out / "report.html")
    assert "<img src=x onerror=alert(1)> & co" in page["text"]
    # only the figures are images: generic_40t has no battery, so no SOC figure
    _assert_images_render(page, ["speed", "elevation", "power", "fuel", "axle_loads"])


def test_compare_report_has_the_runs_side_by_side(browser, tmp_path):
    sc = tmp_path / "s.toml"
    sc.write_text('[truck]\npreset = "eu-40t-etrailer"\n'
                  '[route]\nkind = "paper"\nflat_lengths_m = 300\nramp_length_m = 800\n')
    out = tmp_path / "out"
    p = _run_cli("compare", sc, "--strategies", "conventional,rules", "--out", out, "--json")
    assert p.returncode == 0, p.stderr
    table = json.loads(p.stdout)
    page = _render(browser, out / "report.html")
    _assert_images_render(page, ["speed", "elevation", "power", "soc", "fuel", "axle_loads"])
    tables = {t["cls"]: t for t in page["tables"]}
    assert tables["kpis summary"]["heads"][:3] == ["KPI", "conventional", "rules"]
    from hatsim.report.html import fmt

    cells = tables["comparison"]["cells"]
    assert fmt(table["rules"]["saving_pct"]) in cells
    assert fmt(table["conventional"]["fuel_l_per_100km"]) in cells


def test_vecto_report_renders_tables_images_and_the_job(browser, tmp_path, vecto_dir):
    import hashlib

    from hatsim.report.html import fmt

    job = vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    out = tmp_path / "out"
    p = _run_cli("vecto", job, "--cycle", vecto_dir / "cycles" / "Regional_Delivery.vdri",
                 "--loading", "reference", "--out", out)
    assert p.returncode == 0, p.stderr
    run_kpis = json.loads((out / "kpis.json").read_text())
    page = _render(browser, out / "report.html")
    _assert_images_render(page, ["speed", "elevation", "power", "fuel", "axle_loads"])
    assert page["requests"] == []
    tables = {t["cls"]: t for t in page["tables"]}
    assert fmt(run_kpis["distance_km"]) in tables["kpis summary"]["cells"]
    assert hashlib.sha256(job.read_bytes()).hexdigest() in page["text"]
    assert "40t_Long_Haul_Truck.vmap" in page["text"] and "SavedInDeclMode" in page["text"]
