"""How long the course takes to run: each notebook of notebooks/ top to bottom in a fresh kernel,
and all of notebooks/ under nbval as `make test` runs it. Targets: under 15 s a notebook, under 90 s
for nbval over notebooks/ (on this 2-core machine)."""
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[1]


def main():
    with tempfile.TemporaryDirectory(prefix="kr5-bench-course-") as tmp:
        # as a student runs them: no KR5_FAST (the tests set it for nbval below)
        env = {"MPLBACKEND": "Agg", "PYDEVD_DISABLE_FILE_VALIDATION": "1"}
        for var in ("JUPYTER_CONFIG_DIR", "JUPYTER_DATA_DIR", "JUPYTER_RUNTIME_DIR", "IPYTHONDIR", "MPLCONFIGDIR"):
            env[var] = str(Path(tmp) / var.lower())
        os.environ.update(env)
        os.environ.pop("KR5_FAST", None)
        # the kernels' start-up chatter goes to stderr: keep it out of the figures
        saved = os.dup(2)
        os.dup2(os.open(os.devnull, os.O_WRONLY), 2)
        total = 0.0
        for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
            nb = nbformat.read(path, as_version=4)
            t0 = time.perf_counter()
            NotebookClient(nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}).execute()
            dt = time.perf_counter() - t0
            total += dt
            print(f"{path.name:38s} {dt:5.1f} s  (fresh kernel, start included){'  OVER 15 s' if dt > 15 else ''}",
                  flush=True)
        print(f"{'all notebooks one after another':38s} {total:5.1f} s")
        os.dup2(saved, 2)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "pytest", "--nbval-lax", "-q", "-p", "no:cacheprovider",
                               "-o", "addopts=", "notebooks"], cwd=ROOT, env=dict(os.environ, KR5_FAST="1"),
                              capture_output=True, text=True)
        dt = time.perf_counter() - t0
        last = (proc.stdout.strip().splitlines() or ["(no output)"])[-1]
        print(f"{'nbval over notebooks/':38s} {dt:5.1f} s  ({last})")


if __name__ == "__main__":
    main()
