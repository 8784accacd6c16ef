#!/usr/bin/env python3
"""Opens foresight-monitor's page in headless Chromium and checks what it shows (monitor_page test).

Chromium is driven by its DevTools protocol over --remote-debugging-pipe (file descriptors 3 and 4,
JSON messages ended by a NUL byte): no WebSocket library, no Selenium. The checks:
  - the process table lists the learner and the actor, with the numbers of the monitor's --json
    (the JSON lines it prints, read from MONITOR_JSONL) within a refresh;
  - the three charts have drawn (Chart.js instances with points, canvases with coloured pixels);
  - the AV view shows the VelocityMap's layers as images with pixels, M predicted frames beside M
    frames that came, and five actions with Q-values;
  - a screenshot of the page, kept at SCREENSHOT.
Usage: page_check.py CHROMIUM URL MONITOR_JSONL SCREENSHOT M [--timeout S]
Prints one line per check ("ok ..." / "FAIL ..."); exit 0 when all pass, 1 otherwise.
"""
import base64
import json
import os
import subprocess
import sys
import tempfile
import time


class Browser:
    def __init__(self, chromium, profile):
        to_r, self._to_w = os.pipe()
        self._from_r, from_w = os.pipe()

        def at_3_and_4():  # Chromium reads commands from fd 3 and writes replies to fd 4
            r, w = os.dup(to_r), os.dup(from_w)  # (either may be fd 3 or 4 itself)
            r, w = os.dup2(r, 1000), os.dup2(w, 1001)
            os.dup2(r, 3)
            os.dup2(w, 4)

        self.proc = subprocess.Popen(
            [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--no-default-browser-check",
             "--disable-extensions", "--disable-background-networking", "--disable-sync", "--mute-audio",
             "--remote-debugging-pipe", "--user-data-dir=" + profile, "--window-size=1500,1500", "about:blank"],
            preexec_fn=at_3_and_4, close_fds=False, stdout=subprocess.DEVNULL, stderr=open(profile + ".log", "w"))
        os.close(to_r)
        os.close(from_w)
        self._next = 0
        self._buffer = b""
        self.session = None

    def send(self, method, params=None, session=True, timeout=30):
        self._next += 1
        msg = {"id": self._next, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        os.write(self._to_w, json.dumps(msg).encode() + b"\0")
        deadline = time.time() + timeout
        while time.time() < deadline:
            while b"\0" in self._buffer:
                raw, self._buffer = self._buffer.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self._next:
                    if "error" in reply:
                        raise RuntimeError(method + ": " + json.dumps(reply["error"]))
                    return reply.get("result", {})
            chunk = os.read(self._from_r, 1 << 20)
            if not chunk:
                raise RuntimeError("Chromium closed its pipe (see its log)")
            self._buffer += chunk
        raise RuntimeError(method + ": no reply in %d s" % timeout)

    def open(self, url):
        target = self.send("Target.createTarget", {"url": "about:blank"}, session=False)["targetId"]
        self.session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True}, session=False)["sessionId"]
        self.send("Page.enable")
        self.send("Page.navigate", {"url": url})

    def eval(self, expression):
        r = self.send("Runtime.evaluate", {"expression": expression, "returnByValue": True, "awaitPromise": True})
        if "exceptionDetails" in r:
            raise RuntimeError("page script failed: " + json.dumps(r["exceptionDetails"])[:500])
        return r["result"].get("value")

    def close(self):
        try:
            self.send("Browser.close", session=False, timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


# What the page shows, read from its DOM and canvases (page.html's data-* attributes)
READ_TABLE = """(() => [...document.querySelectorAll('#processes tbody tr')].map(tr => {
  const row = {role: tr.dataset.role, pid: Number(tr.dataset.pid), actor: Number(tr.dataset.actor)};
  for (const td of tr.querySelectorAll('td[data-field]')) row[td.dataset.field] = td.dataset.value === undefined ? null : Number(td.dataset.value);
  return row; }))()"""
READ_CHARTS = """(() => ['chart-throughput', 'chart-loss', 'chart-episodes'].map(id => {
  const canvas = document.getElementById(id);
  const chart = typeof Chart === 'undefined' ? null : Chart.getChart(canvas);
  const points = chart ? chart.data.datasets.map(d => d.data.filter(p => p.y !== null && p.y !== undefined).length) : [];
  const img = canvas.getContext('2d').getImageData(0, 0, canvas.width, canvas.height).data;
  let coloured = 0;
  for (let i = 0; i < img.length; i += 4) if (img[i + 3] > 0 && (img[i] !== img[i + 1] || img[i + 1] !== img[i + 2])) coloured++;
  return {id, chart: !!chart, points, coloured, width: canvas.width};
}))()"""
READ_AV = """(() => {
  const lit = c => { const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; let n = 0;
                     for (let i = 0; i < d.length; i += 4) if (d[i] || d[i + 1] || d[i + 2]) n++; return n; };
  const canv = sel => [...document.querySelectorAll(sel + ' canvas')];
  return {now: canv('#av-now').map(c => ({w: c.width, h: c.height, lit: lit(c)})),
          predicted: canv('#av-predicted').map(lit), arrived: canv('#av-arrived').map(lit),
          actions: [...document.querySelectorAll('#av-actions tbody tr')].map(tr => {
            const td = tr.querySelector('td[data-field=value]');
            return {name: tr.dataset.action, value: td && td.dataset.value !== undefined ? Number(td.dataset.value) : null,
                    cls: tr.className}; }),
          status: document.getElementById('av-status').textContent, stats: window.foresightPage};
})()"""


def json_lines(path):
    out = []
    with open(path) as f:
        for line in f:
            try:
                out.append(json.loads(line))
            except ValueError:
                pass
    return out


def wait_for(what, f, timeout):
    deadline = time.time() + timeout
    last = None
    while time.time() < deadline:
        try:
            last = f()
            if last:
                return last
        except RuntimeError as e:
            last = str(e)
        time.sleep(0.5)
    raise RuntimeError("timed out waiting for " + what + " (last: " + json.dumps(last)[:400] + ")")


def main():
    chromium, url, jsonl, screenshot, m = sys.argv[1:6]
    m = int(m)
    timeout = float(sys.argv[7]) if len(sys.argv) > 7 and sys.argv[6] == "--timeout" else 60
    failures = 0

    def check(ok, what):
        nonlocal failures
        print(("ok   " if ok else "FAIL ") + what, flush=True)
        failures += 0 if ok else 1

    profile = tempfile.mkdtemp(prefix="foresight-chromium-")
    b = Browser(chromium, profile)
    try:
        b.open(url)
        t0 = time.time()
        rows = wait_for("the learner and an actor in the table", lambda: (lambda t: t if {r["role"] for r in t} >= {"learner", "actor"}
                                                                        and all((r.get("env_steps") or 0) > 0 for r in t) else None)(b.eval(READ_TABLE)), timeout)
        print("   the table filled after %.1f s" % (time.time() - t0))
        # the numbers against the monitor's --json: the page shows /api/fleet as fetched at most a
        # refresh ago; the counters it shows lie between the --json lines printed around that fetch
        time.sleep(1.5)
        rows = b.eval(READ_TABLE)
        time.sleep(2.5)  # two more --json lines
        lines = json_lines(jsonl)[-12:]
        for r in rows:
            key = (r["role"], r["pid"])
            seen = [p for line in lines for p in line["processes"] if (p["role"], p["pid"]) == key]
            check(len(seen) > 0, "%s pid %d is in the monitor's --json" % key)
            if not seen:
                continue
            if r["role"] == "actor":
                check(r["actor"] == seen[-1]["actor"], "actor id %d as in --json" % r["actor"])
            for field in ("transitions_total", "env_steps", "version", "rejected"):
                values = [p[field] for p in seen]
                check(r[field] is not None and min(values) <= r[field] <= max(values),
                      "%s %s: page %s, --json %s..%s" % (r["role"], field, r[field], min(values), max(values)))
            for field in ("env_steps_per_s", "transitions_per_s", "epsilon"):
                # a status the page shows is one --json printed too (it prints twice per status);
                # on a loaded machine a late print may skip one: then it lies within their range
                values = [p[field] for p in seen]
                check(r[field] is not None and (any(abs(r[field] - v) <= 1e-6 * max(1, abs(v)) for v in values)
                                                or min(values) <= r[field] <= max(values)),
                      "%s %s: page %s is one of --json's %s" % (r["role"], field, r[field], values))
        charts = wait_for("the charts to draw", lambda: (lambda c: c if all(x["coloured"] > 50 and x["points"] and max(x["points"]) >= 2 for x in c)
                                                         else None)(b.eval(READ_CHARTS)), timeout)
        for c in charts:
            check(c["chart"] and c["coloured"] > 50, "%s: a Chart.js chart with %s points, %d coloured pixels" % (c["id"], c["points"], c["coloured"]))
        av = wait_for("the AV view with predictions and Q-values",
                      lambda: (lambda v: v if len(v["predicted"]) == m and len(v["arrived"]) == m and len(v["actions"]) == 5
                               and all(a["value"] is not None for a in v["actions"]) else None)(b.eval(READ_AV)), timeout)
        print("   AV view: " + av["status"])
        check(len(av["now"]) >= 1 and all(c["w"] > 0 and c["h"] > 0 for c in av["now"]),
              "the VelocityMap now: %d layer image(s) of %dx%d" % (len(av["now"]), av["now"][0]["w"], av["now"][0]["h"]))
        check(sum(c["lit"] for c in av["now"]) > 0, "its layers have %s lit pixels" % [c["lit"] for c in av["now"]])
        check(len(av["predicted"]) == m and all(n > 0 for n in av["predicted"]), "%d predicted frames with pixels %s" % (m, av["predicted"]))
        check(len(av["arrived"]) == m and all(n > 0 for n in av["arrived"]), "%d frames that came, with pixels %s" % (m, av["arrived"]))
        check([a["name"] for a in av["actions"]] == ["LANE_LEFT", "IDLE", "LANE_RIGHT", "FASTER", "SLOWER"],
              "five actions with values %s" % [round(a["value"], 3) for a in av["actions"]])
        check(sum(1 for a in av["actions"] if a["cls"] == "taken") == 1, "one action marked taken")
        shot = b.send("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True})
        png = base64.b64decode(shot["data"])
        with open(screenshot, "wb") as f:
            f.write(png)
        check(png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000, "a screenshot of %d bytes at %s" % (len(png), screenshot))
        errors = b.eval("window.foresightPage.errors")
        check(errors == 0, "the page's requests failed %s time(s)" % errors)
    except RuntimeError as e:
        check(False, str(e))
    finally:
        b.close()
        subprocess.call(["rm", "-rf", profile, profile + ".log"])
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
