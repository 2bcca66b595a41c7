"""Write the report screenshot shown in ``docs/selection.md``.

Run from the repository root (needs the ``chromium`` system package)::

    python docs/make_report_figure.py

Runs ``stent-pymunk select --section examples/neck_ellipse26x22.csv --infrarenal-angle 70
--neck-length 20 --report --out out/report-example --quiet`` and takes a headless-Chromium
screenshot of its ``report.html`` (1400 x 2000 px, the top of the page) into
``docs/images/report.png``.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(ROOT))

from stent_pymunk.selection.html import chromium_screenshot_command  # noqa: E402

OUT = ROOT / "out" / "report-example"
SHOT = ROOT / "docs" / "images" / "report.png"
SELECT = [
    "select",
    "--section",
    "examples/neck_ellipse26x22.csv",
    "--infrarenal-angle",
    "70",
    "--neck-length",
    "20",
    "--report",
    "--out",
    str(OUT),
    "--quiet",
]


def main() -> int:
    """Run the example selection with ``--report`` and screenshot the page."""
    chromium = shutil.which("chromium")
    if chromium is None:
        print("chromium not found (apt-get install chromium)", file=sys.stderr)
        return 1
    subprocess.run(
        [sys.executable, "-m", "stent_pymunk", *SELECT],
        cwd=ROOT,
        check=True,
        stdout=subprocess.DEVNULL,
    )
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            chromium_screenshot_command(chromium, OUT / "report.html", SHOT, profile),
            check=True,
            capture_output=True,
            timeout=120,
        )
    print(f"report: {OUT / 'report.html'}\nscreenshot: {SHOT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
