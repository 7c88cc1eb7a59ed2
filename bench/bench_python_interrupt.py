#!/usr/bin/python3
"""How fast Ctrl-C stops jamfam.jam: SIGINT 1 s into a run of 10^6 seeds; the time from the
signal to KeyboardInterrupt caught in the child (wall clock), and to the child's exit (the
interpreter's teardown included); 5 runs each (issue 17; docs/python.md).

    PYTHONPATH=build/python /usr/bin/python3 bench/bench_python_interrupt.py
"""
import signal
import statistics
import subprocess
import sys
import time

CODE = """import sys, time, jamfam
print('ready', flush=True)
try:
    jamfam.jam(int(sys.argv[1]), 0.1, range(10**6), threads=int(sys.argv[2]))
except KeyboardInterrupt:
    print(time.time(), flush=True)
    sys.exit(0)
sys.exit(1)
"""

for n, threads in ((32, 1), (32, 2), (128, 1)):
    caught, exited = [], []
    for _ in range(5):
        p = subprocess.Popen([sys.executable, "-c", CODE, str(n), str(threads)], stdout=subprocess.PIPE, text=True)
        p.stdout.readline()
        time.sleep(1.0)
        t = time.time()
        p.send_signal(signal.SIGINT)
        out, _ = p.communicate(timeout=60)
        exited.append(time.time() - t)
        assert p.returncode == 0, "not interrupted"
        caught.append(float(out) - t)
    print(f"N = {n}, threads {threads}: SIGINT -> KeyboardInterrupt median {1e3 * statistics.median(caught):.0f} ms "
          f"(max {1e3 * max(caught):.0f}); -> exit median {1e3 * statistics.median(exited):.0f} ms")
