"""Ctrl-C (SIGINT, KeyboardInterrupt) stops a sweep within a second and keeps its checkpoint;
resume=True finishes it."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import kitepower as kp
from conftest import without_seconds

STUDY = {"name": "long", "method": "orbit",
         "axes": [{"parameter": "V0", "range": {"from": 5, "to": 7, "count": 20}},
                  {"parameter": "WLOAD", "range": {"from": 20, "to": 200, "count": 100}}]}

CHILD = textwrap.dedent("""
    import json, sys, time
    import kitepower as kp
    study, out = json.loads(sys.argv[1]), sys.argv[2]
    started = [False]
    def progress(done, total):
        if done > 0 and not started[0]:
            started[0] = True
            print("started", flush=True)
    try:
        kp.sweep(study, threads=2, output=out, progress=progress)
        print(json.dumps({"finished": True}), flush=True)
    except KeyboardInterrupt as e:
        print(json.dumps({"caught": time.time(), "done": len(e.grid.points), "complete": e.grid.complete,
                          "checkpoint": e.checkpoint, "text": str(e),
                          "points": e.grid.points}), flush=True)
""")


def test_keyboard_interrupt_stops_a_sweep_and_keeps_its_checkpoint(tmp_path):
    out = tmp_path / "long.json"
    child = subprocess.Popen([sys.executable, "-c", CHILD, json.dumps(STUDY), str(out)], stdout=subprocess.PIPE,
                             text=True, env=os.environ)
    assert child.stdout.readline().strip() == "started"
    time.sleep(0.5)
    sent = time.time()
    child.send_signal(signal.SIGINT)
    report = json.loads(child.stdout.readline())
    assert child.wait(timeout=60) == 0
    assert "caught" in report, report
    assert report["caught"] - sent < 1.0, report["caught"] - sent
    total = 2000
    assert 0 < report["done"] < total and not report["complete"]
    assert report["checkpoint"] == str(out) + ".checkpoint"
    assert "resume=True" in report["text"]
    lines = (tmp_path / "long.json.checkpoint").read_text().splitlines()
    assert len(lines) >= report["done"]  # the checkpoint's first line may be a header
    assert not out.exists()

    grid = kp.sweep(STUDY, threads=2, output=out, resume=True)
    assert grid.complete and len(grid) == total and out.exists()
    assert not (tmp_path / "long.json.checkpoint").exists()
    by_index = {p["index"]: p for p in grid.points}
    for p in report["points"]:  # the points done before the interrupt are the resumed grid's
        assert by_index[p["index"]] == p
    assert json.loads(out.read_text())["summary"]["points"] == total


def test_keyboard_interrupt_without_output_carries_the_partial_grid():
    import _thread
    import threading
    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    try:
        kp.sweep(STUDY, threads=2)
    except KeyboardInterrupt as e:
        assert e.checkpoint is None
        assert 0 < len(e.grid.points) < 2000 and not e.grid.complete
        assert "resume" not in str(e)
    else:
        raise AssertionError("the sweep was not interrupted")
    finally:
        timer.cancel()
