"""Figures to size a class's machine: ``python hub/size.py NOTEBOOK...`` (docs/class.md quotes them).

Runs each notebook from the top in a fresh kernel, as a student's "Run all" does, and prints the wall
time, the CPU time and the peak memory of its kernel (with every process the kernel started), and
the machine's load average before and after, so that a figure taken on a busy machine says so.
"""
import os
import sys
import threading
import time

import nbformat
import psutil
from jupyter_client import KernelManager
from nbclient import NotebookClient


def _tree_rss(proc: psutil.Process) -> int:
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.Error:
            pass
    return total


def measure(path: str) -> dict:
    nb = nbformat.read(path, as_version=4)
    km = KernelManager(kernel_name="python3", transport_encryption="auto")      # as the course's lab
    client = NotebookClient(nb, km=km, timeout=600, kernel_name="python3", allow_errors=True,
                            resources={"metadata": {"path": os.path.dirname(os.path.abspath(path))}})
    peak, cpu, stop = [0], [0.0], threading.Event()

    def watch():
        while not stop.is_set():
            km = client.km
            pid = getattr(getattr(km, "provisioner", None), "pid", None) if km else None
            if pid:
                try:
                    proc = psutil.Process(pid)
                    peak[0] = max(peak[0], _tree_rss(proc))
                    t = proc.cpu_times()
                    cpu[0] = max(cpu[0], t.user + t.system)
                except psutil.Error:
                    pass
            time.sleep(0.1)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    t0 = time.perf_counter()
    try:
        client.execute()
    finally:
        stop.set()
        watcher.join()
        if km.has_kernel:
            km.shutdown_kernel(now=True)
    return {"notebook": path, "seconds": time.perf_counter() - t0, "cpu_s": cpu[0], "peak_mb": peak[0] / 2**20}


def main(paths) -> int:
    if not paths:
        print(__doc__.split("\n")[0], file=sys.stderr)
        return 2
    load0 = os.getloadavg()[0]
    rows = [measure(p) for p in paths]
    load1 = os.getloadavg()[0]
    for r in rows:
        print(f"{r['notebook']}: {r['seconds']:.1f} s wall, {r['cpu_s']:.1f} s CPU of the kernel, "
              f"peak {r['peak_mb']:.0f} MB")
    n = len(rows)
    print(f"mean: {sum(r['seconds'] for r in rows) / n:.1f} s wall, {sum(r['cpu_s'] for r in rows) / n:.1f} s CPU, "
          f"peak {max(r['peak_mb'] for r in rows):.0f} MB; load average {load0:.1f} before, {load1:.1f} after, "
          f"on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
