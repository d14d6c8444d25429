"""A real headless Chromium (Debian's ``chromium`` and ``chromium-driver``) driven through Selenium,
for the web view's tests, its benchmark and the docs' screenshots.

:func:`missing` says why there is no browser (None: there is one), so a test skips with the
reason.  :class:`Browser` starts one with the flags this machine needs (headless, no sandbox as
root, no GPU, no QUIC, no background networking, component updates or sync, a fresh profile in a
temporary folder), collects the page's console messages, and reads the page's Bokeh models.
Every wait is bounded.
"""
from __future__ import annotations

import shutil
import tempfile
import time

CHROMIUM = ("chromium", "chromium-browser")
DRIVER = "chromedriver"
FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-dev-shm-usage", "--hide-scrollbars")


def _binary() -> str | None:
    return next((p for p in map(shutil.which, CHROMIUM) if p), None)


def missing() -> str | None:
    """Why no browser can be driven here (None: one can)."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[test]')"
    if _binary() is None:
        return "no chromium on PATH (apt-get install -y chromium chromium-driver)"
    if shutil.which(DRIVER) is None:
        return "no chromedriver on PATH (apt-get install -y chromium-driver)"
    return None


class Browser:
    """One headless Chromium window of ``width`` x ``height`` px (a context manager)."""

    def __init__(self, width: int = 1440, height: int = 900):
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service

        self.profile = tempfile.mkdtemp(prefix="gcs-chromium-")
        opts = webdriver.ChromeOptions()
        opts.binary_location = _binary()
        for f in FLAGS + (f"--user-data-dir={self.profile}", f"--window-size={width},{height}"):
            opts.add_argument(f)
        opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
        self.driver = webdriver.Chrome(options=opts, service=Service(shutil.which(DRIVER)))
        self.driver.set_page_load_timeout(120)
        self.driver.set_script_timeout(120)  # a starved browser on a loaded machine answers late, not never
        self.console: list[dict] = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        try:
            self.driver.quit()
        finally:
            shutil.rmtree(self.profile, ignore_errors=True)

    def open(self, url: str) -> None:
        """Go to ``url``; the console messages of the page before are dropped (it is left for a
        blank page first, so none of its messages, a lost server's say, comes after)."""
        self.driver.get("about:blank")
        self.logs()
        self.console = []
        self.driver.get(url)

    def wait_for(self, js: str, timeout_s: float = 30.0, poll_s: float = 0.1, args=()):
        """Poll ``return (js)`` (``args`` as ``arguments``) until it is truthy; returns its value,
        or raises TimeoutError."""
        end = time.monotonic() + timeout_s
        while True:
            v = self.driver.execute_script(f"return ({js});", *args)
            if v:
                return v
            if time.monotonic() > end:
                raise TimeoutError(f"not true after {timeout_s:g} s: {js}")
            time.sleep(poll_s)

    def wait_for_page(self, timeout_s: float = 60.0) -> None:
        """Until BokehJS has rendered the page's document (its models can be read)."""
        self.wait_for("window.Bokeh && Bokeh.documents && Bokeh.documents.length > 0 && "
                      "Bokeh.documents[0].get_model_by_name('vehicles') !== null", timeout_s)
        self.wait_for("Bokeh.index && Bokeh.index.roots && Bokeh.index.roots.length > 0", timeout_s)

    def data(self, name: str) -> dict:
        """The data of the named renderer's (or source's) ColumnDataSource, as lists."""
        return self.driver.execute_script(
            "const m = Bokeh.documents[0].get_model_by_name(arguments[0]);"
            "const src = m.data_source || m.source || m; const d = src.data, out = {};"
            "for (const [k, v] of (d instanceof Map ? d.entries() : Object.entries(d))) out[k] = Array.from(v);"
            "return out;", name)

    def text(self, name: str) -> str:
        """The text of a named Div."""
        return self.driver.execute_script("return Bokeh.documents[0].get_model_by_name(arguments[0]).text;", name)

    def set_slider(self, fraction: float, name: str = "time") -> float:
        """Move the named slider to ``fraction`` of its range, as a person would; returns the value."""
        return self.driver.execute_script(
            "const s = Bokeh.documents[0].get_model_by_name(arguments[0]);"
            "const v = s.start + arguments[1] * (s.end - s.start); s.value = v; s.value_throttled = v; return v;",
            name, fraction)

    def logs(self) -> list[dict]:
        """The console messages since the last call (kept in :attr:`console` too)."""
        got = self.driver.get_log("browser")
        self.console += got
        return got

    def errors(self) -> list[str]:
        """The console errors so far (level SEVERE)."""
        self.logs()
        return [m["message"] for m in self.console if m.get("level") == "SEVERE"]

    def screenshot(self, path) -> str:
        self.driver.save_screenshot(str(path))
        return str(path)
