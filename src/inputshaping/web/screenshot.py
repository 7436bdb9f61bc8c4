"""Save a screenshot of the designer page, drawn by headless Chromium.

``python -m inputshaping.web.screenshot out/designer.png`` starts the app on a free local port,
loads the page in Debian's Chromium (``/usr/bin/chromium``, driven by Playwright) and writes a
PNG once the page has drawn the library's answer. Exit status 2 when Chromium or Playwright is
missing (0 with ``--if-available``, which then only says so).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

CHROMIUM = Path("/usr/bin/chromium")


def _missing() -> str | None:
    if not CHROMIUM.exists():
        return f"Chromium not found at {CHROMIUM} (Debian: apt-get install chromium)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (pip install playwright)"
    return None


def screenshot(out: Path, kinds: Sequence[str] = ("zvd", "ei", "cv", "cheby2"),
               width: int = 1400, height: int = 1000) -> Path:
    """Draw the designer's page comparing `kinds` and write it to `out` as PNG.

    Parameters
    ----------
    out : pathlib.Path
        The PNG to write (its folder must exist); written atomically.
    kinds : sequence of str
        The shapers to compare (names of ``/api/catalog``), set on the page as a user would.
    width, height : int, optional
        The browser window in CSS pixels; the whole page is captured.

    Returns
    -------
    pathlib.Path
        `out`.
    """
    from playwright.sync_api import sync_playwright

    from inputshaping._files import write_with
    from inputshaping.web import running

    with running() as url, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True)
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(url)
            _wait(page, 1)
            for i, kind in enumerate(kinds, start=1):
                rows = page.locator(".shaper-row").count()
                if i > rows:
                    page.click("#add-shaper")
                page.select_option(f".shaper-row:nth-child({i}) select.kind", kind)
            while page.locator(".shaper-row").count() > len(kinds):
                page.click(f".shaper-row:nth-child({len(kinds) + 1}) .remove")
            _wait(page, 2)
            if page.evaluate("document.body.dataset.error"):
                raise RuntimeError(page.evaluate("document.body.dataset.error"))
            png = page.screenshot(full_page=True)
        finally:
            browser.close()
    return write_with(out, lambda tmp: tmp.write_bytes(png))


def _wait(page: Any, updates: int) -> None:
    """Until the page has drawn `updates` answers and the answer to the latest input."""
    page.wait_for_function(f"Number(document.body.dataset.updates) >= {updates} && "
                           "!document.body.dataset.pending", timeout=60_000)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m inputshaping.web.screenshot OUT [--if-available]``."""
    parser = argparse.ArgumentParser(prog="python -m inputshaping.web.screenshot",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="PNG file to write")
    parser.add_argument("--kinds", default="zvd,ei,cv,cheby2",
                        help="shapers to compare, comma-separated (default zvd,ei,cv,cheby2)")
    parser.add_argument("--if-available", action="store_true",
                        help="exit 0 (saying so) when Chromium or Playwright is missing")
    args = parser.parse_args(argv)
    why = _missing()
    if why:
        print(f"no screenshot: {why}", file=sys.stderr)
        return 0 if args.if_available else 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    screenshot(args.out, [k for k in args.kinds.split(",") if k])
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
