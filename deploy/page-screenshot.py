#!/usr/bin/env python3
"""A screenshot of foresight-monitor's page in headless Chromium (docs/img/monitor_page*.png).

Waits until the page shows predicted frames (or --wait seconds), optionally after choosing an actor
and AV slot, then saves the whole page as PNG. Uses the DevTools driver of the monitor_page test.
Usage: deploy/page-screenshot.py URL OUT.png [--actor A] [--slot K] [--wait S] [--chromium PATH]
"""
import argparse
import base64
import os
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "integration"))
from page_check import Browser  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("url")
    ap.add_argument("out")
    ap.add_argument("--actor", type=int)
    ap.add_argument("--slot", type=int, default=0)
    ap.add_argument("--wait", type=float, default=20, help="seconds to wait for the AV view's predicted frames")
    ap.add_argument("--chromium", default=shutil.which("chromium") or "chromium")
    a = ap.parse_args()
    profile = tempfile.mkdtemp(prefix="foresight-chromium-")
    b = Browser(a.chromium, profile)
    try:
        b.open(a.url)
        time.sleep(3)
        if a.actor is not None:
            b.eval("(() => { const s = document.getElementById('av-actor'); s.value = '%d'; "
                   "document.getElementById('av-slot').value = '%d'; })()" % (a.actor, a.slot))
        time.sleep(2.5)  # a chart refresh
        deadline = time.time() + a.wait
        while time.time() < deadline and not b.eval("document.querySelectorAll('#av-predicted canvas').length > 0"):
            time.sleep(0.2)
        shot = b.send("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True})
        with open(a.out, "wb") as f:
            f.write(base64.b64decode(shot["data"]))
        print("page-screenshot: %s" % a.out)
    finally:
        b.close()
        subprocess.call(["rm", "-rf", profile, profile + ".log"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
