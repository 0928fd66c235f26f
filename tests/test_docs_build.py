"""The documentation builds with warnings as errors and works in a browser.

* Every public name of the package is in the API reference (fast).
* ``scripts/build-docs`` builds the site with ``sphinx-build -W`` into a
  temporary directory (slow: the gallery runs).
* The built site is served from ``http.server`` on 127.0.0.1 and opened in
  Debian's headless Chromium, driven over the DevTools protocol with a small
  standard-library websocket client: the start page and a gallery page load
  without console errors, failed requests or requests off this machine, their
  equations are typeset by the MathJax copy the site itself serves, and a
  screenshot of each is taken and checked not to be blank. A deliberately
  broken page checks that the checker sees what it should.
* The layout at 1400 px: the navbar in one row with short titles (the rest
  in the theme's "More" dropdown), no empty "Section Navigation" sidebar and
  no second "On this page" box, API titles that wrap at their dots instead
  of overflowing or being cut, API docstrings whose equations are typeset.
* Every page at 420 px and 1400 px: nothing wider than its box unless the
  box scrolls, no start out of reach on the left, no page that scrolls
  sideways, no figure shown at less than 60 % of its width at 1400 px.
* Every page's text: no placeholder docstring, no object repr, no raw
  markup outside code, no broken TeX, and on a user's page no words of a
  development log. Each check is shown to fail on a page made bad on purpose.
* The values (26) on the Theory page are the package's own.
"""

from __future__ import annotations

import base64
import functools
import hashlib
import html.parser
import http.server
import importlib
import json
import os
import re
import shutil
import socket
import struct
import subprocess
import sys
import threading
import time
import types
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from _api import public_modules

import hysteresis_ftc

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu",
                  "--disable-background-networking", "--disable-component-update",
                  "--no-first-run", "--disable-sync", "--hide-scrollbars"]
# The equations of the paper the Theory page must carry, with their numbers.
PAPER_TAGS = ["1", "2", "3", "5", "6", "8", "9", "10", "11", "12", "13", "19"]


# -- the API reference lists every public name ---------------------------------

def _public_modules():
    return public_modules()


def _documented():
    """``{(module, name)}`` listed in autosummary tables of the pages of
    docs/api/ and of the page the build generates for the found blocks."""
    sys.path.insert(0, str(DOCS))
    try:
        import api_found
    finally:
        sys.path.remove(str(DOCS))
    documented, module = set(), None
    in_table = False
    pages = sorted(p for p in (DOCS / "api").glob("*.rst") if p != api_found.TARGET)
    text = "\n".join([*(p.read_text() for p in pages), api_found.found_blocks_rst()])
    for line in text.splitlines():
        m = re.match(r"\.\. currentmodule:: (\S+)", line)
        if m:
            module = m.group(1)
        if line.startswith(".. autosummary::"):
            in_table = True
            continue
        if in_table:
            if line.strip() and not line.startswith("   "):
                in_table = False
            elif line.startswith("   ") and line.strip() and not line.strip().startswith(":"):
                documented.add((module, line.strip()))
    return documented


def test_every_public_name_is_in_the_api_reference():
    documented = _documented()
    objects = {}
    for module, name in documented:
        obj = getattr(importlib.import_module(module), name)
        objects.setdefault(id(obj), (module, name))
    missing = []
    for modname in _public_modules():
        mod = importlib.import_module(modname)
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if isinstance(obj, types.ModuleType):
                assert obj.__name__ in _public_modules(), obj.__name__
                continue
            if (modname, name) not in documented and id(obj) not in objects:
                missing.append(f"{modname}.{name}")
    assert not missing, f"public names missing from the pages of docs/api/: {missing}"


def test_every_documented_name_exists():
    for module, name in _documented():
        assert name in importlib.import_module(module).__all__, f"{module}.{name}"


# -- the build ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site built by scripts/build-docs (-W) into a temporary directory."""
    out = tmp_path_factory.mktemp("docs") / "html"
    env = dict(os.environ, PYTHON=sys.executable, MPLBACKEND="Agg")
    start = time.perf_counter()
    proc = subprocess.run(["bash", str(ROOT / "scripts" / "build-docs"), "--no-install",
                           str(out)], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=900)
    wall = time.perf_counter() - start
    assert proc.returncode == 0, (
        f"docs build failed (exit {proc.returncode}):\n{proc.stdout[-4000:]}\n"
        f"{proc.stderr[-8000:]}")
    print(f"docs built in {wall:.0f} s")
    return out


@pytest.mark.slow
def test_docs_build_with_warnings_as_errors(site):
    for page in ["index.html", "getting_started.html", "theory.html",
                 "performance.html", "changelog.html", "api/index.html",
                 "auto_examples/index.html", "user_guide/extending.html"]:
        assert (site / page).is_file(), page
    examples = sorted((ROOT / "examples").glob("*/plot_*.py"))
    for script in examples:
        html = (site / "auto_examples" / script.parent.name / f"{script.stem}.html").read_text()
        assert "sphx-glr-single-img" in html or "sphx-glr-multi-img" in html, script
    for module, name in _documented():
        assert (site / "api" / "generated" / f"{module}.{name}.html").is_file()
    assert (site / "_static" / "mathjax" / "tex-svg-full.js").stat().st_size > 1e6


@pytest.mark.slow
def test_the_site_needs_no_network(site):
    external = re.compile(r"""<(?:script|link|img)[^>]+(?:src|href)=["'](?:https?:)?//""")
    for page in site.rglob("*.html"):
        text = page.read_text(errors="replace")
        hit = external.search(text)
        assert hit is None, f"{page.relative_to(site)} loads {hit.group(0)!r}"


@pytest.mark.slow
def test_theory_carries_the_papers_equation_numbers(site):
    text = (site / "theory.html").read_text()
    for tag in PAPER_TAGS:
        assert f"\\tag{{{tag}}}" in text, f"equation ({tag}) missing"


# -- a minimal DevTools protocol client ----------------------------------------

class WebSocket:
    """A text-frame websocket client (RFC 6455), enough for the DevTools protocol."""

    GUID = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11"

    def __init__(self, url, timeout=60.0):
        parts = urllib.parse.urlsplit(url)
        self.sock = socket.create_connection((parts.hostname, parts.port), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((
            f"GET {parts.path} HTTP/1.1\r\nHost: {parts.hostname}:{parts.port}\r\n"
            "Upgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise ConnectionError("websocket handshake: connection closed")
            head += chunk
        head, self.buf = head.split(b"\r\n\r\n", 1)
        accept = base64.b64encode(hashlib.sha1((key + self.GUID).encode()).digest())
        if b" 101 " not in head.split(b"\r\n")[0] or accept not in head:
            raise ConnectionError(f"websocket handshake refused: {head[:200]!r}")

    def send(self, text):
        data = text.encode()
        header = bytearray([0x81])
        n = len(data)
        if n < 126:
            header.append(0x80 | n)
        elif n < 1 << 16:
            header += bytes([0x80 | 126]) + struct.pack(">H", n)
        else:
            header += bytes([0x80 | 127]) + struct.pack(">Q", n)
        mask = os.urandom(4)
        masked = (np.frombuffer(data, np.uint8)
                  ^ np.resize(np.frombuffer(mask, np.uint8), n)).tobytes()
        self.sock.sendall(bytes(header) + mask + masked)

    def _read(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(1 << 16)
            if not chunk:
                raise ConnectionError("websocket closed")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def recv(self):
        message = b""
        while True:
            b1, b2 = self._read(2)
            n = b2 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            mask = self._read(4) if b2 & 0x80 else None
            payload = self._read(n)
            if mask:
                payload = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
            opcode = b1 & 0x0F
            if opcode == 0x8:
                raise ConnectionError("websocket closed by the browser")
            if opcode == 0x9:  # ping
                continue
            message += payload
            if b1 & 0x80:
                return message.decode()

    def close(self):
        self.sock.close()


class Browser:
    """Headless Chromium with one page, driven over the DevTools protocol."""

    def __init__(self, user_data_dir, width=1280, height=900):
        self.proc = subprocess.Popen(
            [CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={user_data_dir}",
             "--remote-debugging-port=0", f"--window-size={width},{height}",
             "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        port_file = Path(user_data_dir) / "DevToolsActivePort"
        deadline = time.monotonic() + 60
        while not (port_file.is_file() and port_file.read_text().strip()):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.close()
                raise RuntimeError("chromium did not start its DevTools server")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        pages = []
        while not pages and time.monotonic() < deadline:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list") as r:
                pages = [p for p in json.load(r) if p.get("type") == "page"]
            time.sleep(0.1)
        self.ws = WebSocket(pages[0]["webSocketDebuggerUrl"])
        self.next_id = 0
        self.events = []
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.call(f"{domain}.enable")
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height,
                  deviceScaleFactor=1, mobile=False)

    def call(self, method, **params):
        self.next_id += 1
        me = self.next_id
        self.ws.send(json.dumps({"id": me, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == me:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            if "method" in msg:
                self.events.append(msg)

    def wait_for(self, method, timeout=60.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for ev in self.events:
                if ev["method"] == method:
                    return ev
            self.ws.sock.settimeout(max(0.1, deadline - time.monotonic()))
            msg = json.loads(self.ws.recv())
            if "method" in msg:
                self.events.append(msg)
        raise TimeoutError(method)

    def open(self, url, timeout=60.0):
        """Load ``url``; return the report of what happened on the page."""
        self.events.clear()
        self.call("Page.navigate", url=url)
        self.wait_for("Page.loadEventFired", timeout)
        result = self.call("Runtime.evaluate", awaitPromise=True, returnByValue=True,
                           expression=_PAGE_PROBE)
        if "exceptionDetails" in result:
            raise RuntimeError(f"probe failed: {result['exceptionDetails']}")
        report = result["result"]["value"]
        report["problems"] = self.problems(url)
        return report

    def problems(self, url):
        """Console errors, exceptions, failed and off-machine requests."""
        origin = "{0.scheme}://{0.netloc}/".format(urllib.parse.urlsplit(url))
        found = []
        for ev in self.events:
            method, p = ev["method"], ev.get("params", {})
            if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                text = " ".join(str(a.get("value", a.get("description", "")))
                                for a in p.get("args", []))
                found.append(f"console.{p['type']}: {text}")
            elif method == "Runtime.exceptionThrown":
                d = p.get("exceptionDetails", {})
                found.append("exception: " + d.get("exception", {}).get(
                    "description", d.get("text", "")))
            elif method == "Log.entryAdded" and p["entry"].get("level") == "error":
                found.append(f"log: {p['entry'].get('text')} {p['entry'].get('url', '')}")
            elif method == "Network.loadingFailed" and not p.get("canceled"):
                found.append(f"request failed: {p.get('errorText')}")
            elif method == "Network.responseReceived" and p["response"]["status"] >= 400:
                found.append(f"HTTP {p['response']['status']}: {p['response']['url']}")
            elif method == "Network.requestWillBeSent":
                target = p["request"]["url"]
                if not target.startswith((origin, "data:", "blob:", "about:")):
                    found.append(f"request off this machine: {target}")
        return found

    def resize(self, width, height=900):
        """Emulate a window of ``width`` x ``height`` CSS pixels."""
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height,
                  deviceScaleFactor=1, mobile=False)

    def evaluate(self, expression):
        """The value of a JavaScript expression on the current page."""
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"evaluation failed: {result['exceptionDetails']}")
        return result["result"]["value"]

    def screenshot(self, path):
        data = self.call("Page.captureScreenshot", format="png")["data"]
        Path(path).write_bytes(base64.b64decode(data))
        return Path(path)

    def close(self):
        try:
            if getattr(self, "ws", None) is not None:
                try:
                    self.call("Browser.close")
                except (ConnectionError, OSError, RuntimeError):
                    pass
                self.ws.close()
        finally:
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)


# Runs in the page once it has loaded: waits for MathJax, then counts.
_PAGE_PROBE = """
(async () => {
  const mj = window.MathJax;
  if (mj && mj.startup && mj.startup.promise) { await mj.startup.promise; }
  const math = document.querySelectorAll('div.math, span.math');
  const typeset = document.querySelectorAll('mjx-container');
  const svgs = document.querySelectorAll('mjx-container > svg');
  const errors = document.querySelectorAll('mjx-merror, [data-mjx-error]');
  const labels = Array.from(document.querySelectorAll('mjx-assistive-mml mlabeledtr'))
      .map(e => e.firstElementChild ? e.firstElementChild.textContent.trim() : '');
  const imgs = Array.from(document.images);
  const overflowing = Array.from(document.querySelectorAll('mjx-container[display="true"]'))
      .filter(c => c.firstElementChild &&
              c.firstElementChild.getBoundingClientRect().width >
                  c.getBoundingClientRect().width + 1)
      .map(c => c.parentElement.textContent.trim().slice(0, 60));
  return {
    title: document.title,
    mathjax_version: mj && mj.version ? mj.version : null,
    math: math.length, typeset: typeset.length, svgs: svgs.length,
    math_errors: errors.length, labels: labels,
    raw_tex: Array.from(math).filter(e => !e.querySelector('mjx-container'))
        .map(e => e.textContent.slice(0, 80)),
    overflowing: overflowing,
    images: imgs.length,
    broken_images: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src),
  };
})()
"""


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def served(site):
    """The built site on http://127.0.0.1:<free port>/."""
    handler = functools.partial(_QuietHandler, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/", site
    server.shutdown()
    server.server_close()


@pytest.fixture
def browser(tmp_path):
    assert Path(CHROMIUM).is_file(), (
        "Debian's chromium is needed for the browser check: apt-get install chromium "
        "(scripts/setup-and-test installs it)")
    b = Browser(tmp_path / "profile")
    yield b
    b.close()


def _not_blank(png):
    import matplotlib.image

    img = matplotlib.image.imread(str(png))
    assert img.shape[:2] == (900, 1280)
    grey = img[..., :3].mean(axis=2)
    inked = np.mean(grey < 0.9)
    assert grey.std() > 0.05 and inked > 0.01, f"{png} looks blank"


def _keep(png):
    """Copy a screenshot to $DOCS_SCREENSHOTS when set (to look at it)."""
    where = os.environ.get("DOCS_SCREENSHOTS")
    if where:
        Path(where).mkdir(parents=True, exist_ok=True)
        shutil.copy(png, Path(where) / png.name)


@pytest.mark.slow
def test_start_page_in_a_browser(served, browser, tmp_path):
    base, _ = served
    report = browser.open(base + "index.html")
    assert report["problems"] == []
    assert report["mathjax_version"].startswith("3.")
    assert report["math"] >= 2 and report["typeset"] == report["math"], report
    assert report["overflowing"] == []
    assert report["svgs"] == report["typeset"] and report["math_errors"] == 0
    assert report["raw_tex"] == []
    assert "(2)" in report["labels"], report["labels"]
    png = browser.screenshot(tmp_path / "start_page.png")
    _not_blank(png)
    _keep(png)


@pytest.mark.slow
def test_gallery_page_in_a_browser(served, browser, tmp_path):
    base, _ = served
    report = browser.open(base + "auto_examples/hysteresis/plot_bouc_wen_loop.html")
    assert report["problems"] == []
    assert report["math"] >= 5 and report["typeset"] == report["math"], report
    assert report["math_errors"] == 0 and report["raw_tex"] == []
    assert report["images"] >= 2 and report["broken_images"] == []
    png = browser.screenshot(tmp_path / "gallery_page.png")
    _not_blank(png)
    _keep(png)


@pytest.mark.slow
def test_theory_page_numbers_its_equations_as_the_paper(served, browser):
    base, _ = served
    report = browser.open(base + "theory.html")
    assert report["problems"] == []
    assert report["typeset"] == report["math"] and report["math_errors"] == 0
    assert report["overflowing"] == [], "equations wider than the page"
    labels = [lab.strip("()") for lab in report["labels"]]
    assert labels == PAPER_TAGS, labels
    assert report["images"] >= 3 and report["broken_images"] == []


@pytest.mark.slow
def test_the_browser_check_sees_a_broken_page(served, browser):
    base, site = served
    (site / "_broken_check.html").write_text(
        "<html><head><script src='_static/no-such-file.js'></script>"
        f"<script src='{base}_static/mathjax/tex-svg-full.js' async></script></head>"
        "<body><div class='math'>\\[ \\frac{1}{ \\]</div>"
        "<div class='math'>\\[ " + " + ".join(f"x_{{{k}}}" for k in range(300)) + " \\]</div>"
        "<script>console.error('deliberate error');</script>"
        "<script>setTimeout(() => { undefinedFunction(); }, 10);</script>"
        "</body></html>")
    try:
        report = browser.open(base + "_broken_check.html")
        time.sleep(0.5)
        problems = browser.problems(base + "_broken_check.html")
    finally:
        (site / "_broken_check.html").unlink()
    text = "\n".join(problems)
    assert "console.error: deliberate error" in text
    assert "undefinedFunction" in text
    assert "HTTP 404" in text and "no-such-file.js" in text
    assert report["math_errors"] >= 1 or report["raw_tex"], report
    assert len(report["overflowing"]) == 1, report["overflowing"]


# -- the signal names are documented where a newcomer looks for them -------------

def test_the_results_page_lists_every_output_of_closed_loop():
    import sympy as sp

    x1, x2, w = sp.symbols("x1 x2 w")
    model = hysteresis_ftc.StrictFeedbackModel(
        x=[x1, x2], phi=[x1**2, 0], beta=[1, 1 + x1**2], b_sign=[1, 1],
        xi=[w], psi=[-w + x1], phi_xi=[[0]])
    loop = hysteresis_ftc.systems.closed_loop(model, a=[0.5], c=[5, 5])
    bases = {label.split("[")[0] for label in loop.output_labels}
    text = (DOCS / "user_guide" / "results.rst").read_text()
    table = text[text.index("Signal names"):text.index("Metrics and figures")]
    missing = sorted(b for b in bases
                     if f"``{b}``" not in table and f"``{b}[i]``" not in table
                     and f"``{b}[j]``" not in table)
    assert missing == [], f"outputs of closed_loop missing from results.rst: {missing}"
    assert "response.output_labels" in table and "unknown signal name" in table
    assert 'response.outputs["u[0]"]' in table


# -- the layout at 1400 px: navbar, sidebars, titles ---------------------------------

# The header's parts (brand, links, "More", search, colour switcher): their
# boxes, and the header's height.
_NAVBAR_PROBE = """
(() => {
  const header = document.querySelector('.bd-header');
  const parts = Array.from(header.querySelectorAll(
      '.navbar-brand, .navbar-header-items__center .navbar-nav > li.nav-item, '
      + '.navbar-header-items__end .navbar-item'))
    .filter(e => e.offsetParent !== null && e.getBoundingClientRect().width > 0)
    .map(e => { const r = e.getBoundingClientRect();
                return {text: e.innerText.trim().split('\\n')[0], top: r.top,
                        bottom: r.bottom, right: r.right}; });
  const links = Array.from(document.querySelectorAll(
      '.navbar-header-items__center .navbar-nav a.nav-link'))
    .map(a => a.textContent.trim());
  return {height: header.getBoundingClientRect().height, parts: parts, links: links,
          more: !!header.querySelector('#pst-nav-more-links'),
          width: document.documentElement.clientWidth};
})()
"""

# The primary sidebar (shown? links in it?), boxes titled "On this page",
# and the page's title: overflowing, and the characters it wraps after.
_LAYOUT_PROBE = """
(() => {
  const prim = document.querySelector('.bd-sidebar-primary');
  const shown = !!prim && prim.offsetParent !== null && prim.getBoundingClientRect().width > 0;
  // links a reader sees there (the sidebar also holds the header's links for
  // narrow screens, hidden at this width)
  const primLinks = prim ? Array.from(prim.querySelectorAll('a'))
      .filter(a => a.offsetParent !== null && a.getBoundingClientRect().width > 0
                   && !a.closest('.sidebar-header-items')
                   && a.textContent.trim() !== 'Collapse Sidebar').length : 0;
  const toc = document.querySelector('.bd-sidebar-secondary .page-toc');
  const contents = document.querySelectorAll('.bd-article .contents, .bd-article nav.contents');
  const h1 = document.querySelector('.bd-article h1');
  const article = document.querySelector('.bd-article');
  const breaks = [];
  if (h1) {
    const walker = document.createTreeWalker(h1, NodeFilter.SHOW_TEXT);
    let last = null, prev = '';
    while (walker.nextNode()) {
      const node = walker.currentNode;
      if (node.parentElement.closest('a.headerlink')) continue;
      for (let i = 0; i < node.length; i++) {
        if (!node.data[i].trim()) { prev = node.data[i]; continue; }
        const range = document.createRange();
        range.setStart(node, i); range.setEnd(node, i + 1);
        const top = Math.round(range.getBoundingClientRect().top);
        if (last !== null && top > last + 2) breaks.push(prev);
        last = top; prev = node.data[i];
      }
    }
  }
  return {primary_shown: shown, primary_links: primLinks,
          page_toc: !!toc && toc.offsetParent !== null, contents_boxes: contents.length,
          title: h1 ? h1.textContent.replace('#', '').trim() : null,
          title_overflows: h1 ? h1.scrollWidth > h1.clientWidth + 1
                               || h1.getBoundingClientRect().right
                                  > article.getBoundingClientRect().right + 1 : null,
          title_breaks_after: breaks};
})()
"""

# Every top-level page, a section page, a gallery page and API pages, the
# longest API title among them.
_LAYOUT_PAGES = ["index.html", "getting_started.html", "theory.html", "studies.html",
                 "performance.html", "changelog.html", "user_guide/index.html",
                 "auto_examples/hysteresis/plot_bouc_wen_loop.html", "api/index.html"]


def _api_pages(site, n=3):
    pages = sorted((site / "api" / "generated").glob("*.html"),
                   key=lambda p: -len(p.stem))
    return [f"api/generated/{p.name}" for p in pages[:n]] + [
        "api/generated/hysteresis_ftc.blocks.bouc_wen_actuator.html"]


@pytest.mark.slow
def test_the_navbar_is_one_row_at_1400_px(served, browser, tmp_path):
    base, site = served
    browser.resize(1400)
    for page in _LAYOUT_PAGES + _api_pages(site, 1):
        browser.open(base + page)
        nav = browser.evaluate(_NAVBAR_PROBE)
        assert nav["width"] == 1400
        assert len(nav["parts"]) >= 7, nav["parts"]  # brand, 5 links, More, search, ...
        # one row: a horizontal line crosses every part
        assert max(p["top"] for p in nav["parts"]) < min(p["bottom"] for p in nav["parts"]), \
            (page, nav["parts"])
        assert nav["height"] < 80, (page, nav["height"])
        assert max(p["right"] for p in nav["parts"]) <= 1400
        # short titles, and the theme's dropdown for the rest: adding a page
        # cannot push the navbar onto a second row
        assert all(len(text) <= 16 for text in nav["links"]), nav["links"]
        assert nav["more"], "the pages after the fifth belong in the 'More' dropdown"
    png = browser.screenshot(tmp_path / "navbar_1400.png")
    _keep(png)


@pytest.mark.slow
def test_no_empty_sidebar_and_one_on_this_page(served, browser, tmp_path):
    base, _ = served
    browser.resize(1400)
    for page in _LAYOUT_PAGES:
        browser.open(base + page)
        layout = browser.evaluate(_LAYOUT_PROBE)
        assert not layout["primary_shown"] or layout["primary_links"] > 0, (page, layout)
        assert not (layout["page_toc"] and layout["contents_boxes"]), (page, layout)
    browser.open(base + "theory.html")
    assert browser.evaluate(_LAYOUT_PROBE)["primary_shown"] is False
    png = browser.screenshot(tmp_path / "theory_1400.png")
    _keep(png)


@pytest.mark.slow
def test_api_titles_wrap_at_their_dots_and_never_overflow(served, browser, tmp_path):
    base, site = served
    browser.resize(1400)
    for page in _api_pages(site):
        browser.open(base + page)
        layout = browser.evaluate(_LAYOUT_PROBE)
        assert layout["title"] == Path(page).stem, layout
        assert not layout["title_overflows"], (page, layout)
        assert set(layout["title_breaks_after"]) <= {"."}, (page, layout)
    png = browser.screenshot(tmp_path / "api_title_1400.png")
    _keep(png)


# Module docstrings on the API pages whose equations are typeset, not ASCII.
_MATH_MODULES = ["hysteresis_ftc.gains", "hysteresis_ftc.systems.paper",
                 "hysteresis_ftc.systems.zero_dynamics_example", "hysteresis_ftc.iss",
                 "hysteresis_ftc.studies.builtin.actuator_lag"]


@pytest.mark.slow
def test_api_docstrings_typeset_their_equations(served, browser):
    base, site = served
    for module in _MATH_MODULES:
        # the page of the API reference that documents the module
        anchor = f'id="module-{module}"'
        pages = [p for p in sorted((site / "api").glob("*.html")) if anchor in p.read_text()]
        assert len(pages) == 1, (module, pages)
        report = browser.open(base + f"api/{pages[0].name}")
        assert report["problems"] == [] and report["math_errors"] == 0
        assert report["raw_tex"] == []
        section = browser.evaluate(f"""(() => {{
            const s = document.getElementById('module-{module}');
            return s ? {{text: s.innerText, math: s.querySelectorAll('mjx-container').length}}
                     : null; }})()""")
        assert section is not None, module
        assert section["math"] >= 1, module
        # no derivative written in ASCII ("x1' = ...")
        assert re.search(r"[A-Za-z0-9_)]' =", section["text"]) is None, (module, section)


# -- every page: layout at 420 px and 1400 px, text ---------------------------------

def _site_pages(site):
    """Every page of the built site (the highlighted source listings of
    ``_modules/`` and Sphinx's search page aside)."""
    skip = {"_static", "_sources", "_modules", "_images", "_downloads"}
    return sorted(str(p.relative_to(site)) for p in site.rglob("*.html")
                  if not skip & set(p.relative_to(site).parts)
                  and p.name not in ("search.html",) and not p.name.startswith("_"))


# Everything in the article and in the links to the previous and next pages
# that reaches outside its box: the nearest ancestor that clips or scrolls,
# else the article. Inside a box that scrolls sideways only a start out of
# reach (left of the box) counts: the rest is a scrollbar away.
_OVERFLOW_PROBE = (Path(__file__).with_name("_overflow_probe.js")).read_text() \
    if Path(__file__).with_name("_overflow_probe.js").is_file() else None


@pytest.mark.slow
def test_every_page_fits_420_and_1400_px(served, browser):
    base, site = served
    problems = []
    for page in _site_pages(site):
        browser.resize(1400)
        browser.open(base + page)
        for width in (1400, 420):
            browser.resize(width)
            report = browser.evaluate(_OVERFLOW_PROBE)
            if report["page_scrolls"]:
                problems.append(f"{page} at {width} px: the page scrolls sideways")
            problems += [f"{page} at {width} px: {item}" for item in report["overflowing"]]
            if width == 1400:
                problems += [f"{page}: figure {item}, too small to read"
                             for item in report["shrunk"]]
    assert problems == [], "\n".join(problems[:60])


@pytest.mark.slow
def test_the_layout_check_sees_what_overflows(served, browser):
    base, site = served
    (site / "_overflow_check.html").write_text(
        "<html><body><article class='bd-article' style='width: 300px'>"
        "<div id='wide' style='width: 600px'>a box wider than the article</div>"
        "<div style='overflow-x: hidden; width: 200px'><span style='display: inline-block;"
        " width: 400px'>cut by its box</span></div>"
        "<div style='overflow-x: auto; width: 200px'><div style='width: 400px'>"
        "scrolls</div></div>"
        "<div style='overflow-x: auto; width: 200px; display: flex; "
        "flex-direction: row-reverse'><div style='flex: none; width: 400px'>"
        "out of reach on the left</div></div>"
        "<img alt='wide' src=\"data:image/svg+xml,<svg xmlns='http://www.w3.org/2000/svg' "
        "width='2000' height='100'></svg>\" style='max-width: 100%'>"
        "</article></body></html>")
    try:
        browser.resize(1400)
        browser.open(base + "_overflow_check.html")
        report = browser.evaluate(_OVERFLOW_PROBE)
    finally:
        (site / "_overflow_check.html").unlink()
    text = "\n".join(report["overflowing"])
    assert "a box wider than the article" in text and "cut by its box" in text
    assert "out of reach on the left" in text and "left by" in text
    assert "scrolls\"" not in text and len(report["overflowing"]) == 3, text
    assert len(report["shrunk"]) == 1 and "of its 2000" in report["shrunk"][0], report


_PLACEHOLDERS = ["Built-in immutable sequence", "Built-in mutable sequence",
                 "Initialize self.", "Create and return a new object",
                 "dict() -> new empty dictionary", "str(object='') -> str",
                 "int([x]) -> integer", "float(x=0, /)", "frozenset() -> empty frozenset",
                 "Return self==value"]
_REPR = re.compile(r"<[\w.]+ object at 0x[0-9a-fA-F]+>|\b(?:Text|Legend)\(-?[\d.]+, -?[\d.]+")
_RAW_MARKUP = re.compile(r"``|:(?:func|class|meth|mod|attr|data|exc|obj|ref|doc|math|term)"
                         r":`")
# words of a development log, not of a page for users
_PROCESS_WORDS = re.compile(
    r"development machine|load average|before/after|\(before\)|\bissue \d+|"
    r"the commit before|an earlier run|reading notes|the tests? checks?\b|"
    r"tests/test_\w+\.py|benchmarks/\w+\.py|\bpre-commit\b|\blinter\b",
    re.IGNORECASE)
# pages for contributors (the Extending page says how a part is added and
# tested), which speak of the tests and the tools
_CONTRIBUTOR_PAGES = {"contributing.html", "extending.html"}


class _ArticleText(html.parser.HTMLParser):
    """A page's article as text: all of it, without code blocks, and without any code."""

    _VOID = {"br", "img", "hr", "input", "meta", "link", "wbr", "col", "source", "area"}

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack = []  # per open tag inside the article: None, "block" or "inline"
        self.inside = False
        self.all, self.no_blocks, self.prose, self.math = [], [], [], []

    def handle_starttag(self, tag, attrs):
        classes = (dict(attrs).get("class") or "").split()
        if not self.inside:
            self.inside = tag == "article" and "bd-article" in classes
            return
        if tag in self._VOID:
            return
        if "math" in classes:
            self.stack.append("math")
        elif tag in ("pre", "script", "style"):
            self.stack.append("block")
        elif tag == "code":
            self.stack.append("inline")
        else:
            self.stack.append(None)

    def handle_endtag(self, tag):
        if not self.inside or tag in self._VOID:
            return
        if not self.stack:
            self.inside = False  # the article's own end
            return
        self.stack.pop()

    def handle_data(self, data):
        if not self.inside:
            return
        self.all.append(data)
        if "math" in self.stack:
            self.math.append(data)
        elif "block" not in self.stack:
            self.no_blocks.append(data)
            if "inline" not in self.stack:
                self.prose.append(data)

    def texts(self, text):
        self.feed(text)
        return (" ".join(self.all), " ".join(self.no_blocks), " ".join(self.prose),
                " ".join(self.math))


def page_text_problems(page, text):
    """What a page's text must not carry: placeholder docstrings, object
    reprs, raw markup outside code, and (on pages for users) process words."""
    everything, no_blocks, prose, math = _ArticleText().texts(text)
    problems = [f"{page}: placeholder docstring {p!r}" for p in _PLACEHOLDERS
                if p in everything]
    problems += [f"{page}: object repr {m.group(0)!r}" for m in _REPR.finditer(everything)]
    # a doubled backslash before a command (`\\sum` for `\sum`) is a line break
    # and the command's name as text: an escape meant for a non-raw docstring
    problems += [f"{page}: broken TeX {m.group(0)!r}"
                 for m in re.finditer(r"\\\\[A-Za-z]+", math)]
    problems += [f"{page}: raw markup ...{prose[max(0, m.start() - 40):m.end() + 20]!r}..."
                 for m in _RAW_MARKUP.finditer(prose)]
    if Path(page).name not in _CONTRIBUTOR_PAGES:
        problems += [f"{page}: {m.group(0)!r} in "
                     f"...{no_blocks[max(0, m.start() - 50):m.end() + 30]!r}..."
                     for m in _PROCESS_WORDS.finditer(no_blocks)
                     # a benchmark named as the command that runs it is a user's command
                     if not (m.group(0).startswith("benchmarks/")
                             and no_blocks[:m.start()].rstrip().endswith("python"))]
    return problems


@pytest.mark.slow
def test_no_page_carries_placeholders_reprs_raw_markup_or_process_words(site):
    problems = []
    for page in _site_pages(site):
        problems += page_text_problems(page, (site / page).read_text(errors="replace"))
    assert problems == [], "\n".join(problems[:80])


def test_the_text_check_sees_each_problem():
    page = ("<html><body><article class='bd-article'><p>Measured on the development "
            "machine, see <code>tests/test_cvode.py</code>; default=``x``.</p>"
            "<dl><dd>Built-in immutable sequence.</dd></dl>"
            "<div class='sphx-glr-script-out'><pre>&lt;matplotlib.legend.Legend object "
            "at 0x7f00&gt;\nText(0.5, 1.0, 'title')</pre></div>"
            "<pre>``literal in code is fine``</pre>"
            "<div class='math notranslate'>\\[ v = p_0 + \\\\sum_i p_i \\]</div>"
            "<p>Run <code>python benchmarks/bench_simulation.py</code>.</p>"
            "</article><p>outside the article: issue 15</p></body></html>")
    problems = "\n".join(page_text_problems("user.html", page))
    assert "placeholder docstring" in problems
    assert problems.count("object repr") == 2
    assert "raw markup" in problems and "default=" in problems
    assert "literal in code is fine" not in problems
    assert "broken TeX" in problems and "sum" in problems
    assert "development machine" in problems and "tests/test_cvode.py" in problems
    assert "issue 15" not in problems and "bench_simulation" not in problems
    assert page_text_problems("contributing.html", page.replace("``x``", "x")) != []
    assert not [p for p in page_text_problems("contributing.html", page)
                if p.startswith("contributing.html: 'development machine'")]


def test_the_theory_page_shows_the_values_26_the_package_uses():
    from hysteresis_ftc.systems import paper

    text = (DOCS / "theory.rst").read_text()
    table = text[text.index(".. _paper-values:"):text.index(".. _paper-references:")]
    p, truth = paper.PARAMETERS, paper.TRUTH

    def g(values):
        return ", ".join(f"{v:g}" for v in values)

    act = p["actuators"]
    for shown in [f"- {g(truth['a'])}\n", f"- {g(truth['b'])}\n",
                  f"- {g([act[k] for k in ('mu1', 'mu2', 'chi1', 'chi2', 'L')])}\n",
                  f":math:`[{g(p['x0'])}]`", f"- {g(p['c'])}\n",
                  f"- {g([*p['a_hat0'], p['Gamma']])}\n",
                  f":math:`[{g(p['k_hat0'])}]`, :math:`{p['Gamma_k']:g} I_3`"]:
        assert shown in table, f"the Theory page's values (26) lack {shown!r}"
    (stuck2, _), (loss, stuck) = paper.CASES[2], paper.CASES[3]
    assert f"sticks at\n:math:`u_1 = {stuck2.value:g}` from :math:`t = {stuck2.at:g}` s" in table
    assert f":math:`u_2 = {stuck.value:g}` from :math:`t = {stuck.at:g}` s" in table
    assert f"(:math:`\\rho_1 = {loss.rho:g}`) from :math:`t = {loss.at:g}` s" in table
