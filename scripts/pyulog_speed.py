"""Times pyulog parsing a ULog file: python3 scripts/pyulog_speed.py FILE.ulg PASSES (pip install pyulog)."""
import os, sys, time
from pyulog import ULog
p = sys.argv[1]; n = int(sys.argv[2]); size = os.path.getsize(p)
r = []; c0 = time.process_time(); w0 = time.perf_counter()
for _ in range(n):
    t = time.perf_counter(); ULog(p); r.append(size / (time.perf_counter() - t) / 1e6)
cpu = time.process_time() - c0; wall = time.perf_counter() - w0
r.sort()
print(f"pyulog {n} passes: best {r[-1]:.1f} MB/s, median {r[len(r)//2]:.1f} MB/s wall; "
      f"{n*size/cpu/1e6:.1f} MB/s per CPU-second ({cpu:.2f} s CPU, {wall:.2f} s wall)")
