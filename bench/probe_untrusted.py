"""The probe of issue #20: every class of bad input the issue lists, several variants each,
through each subcommand it reaches (model, analyze, simulate, batch). Each case runs the CLI in
a fresh process (its own session) with a wall limit; the peak memory is the larger of the
process's own maximum RSS (``wait4``) and the summed RSS of its process tree sampled every
20 ms (workers a batch forks count too).

A case passes (criterion ``error``) when it exits 2 with exactly one line on stderr, within 5 s
and 500 MB, and :data:`corpus.MARKER` (planted in every secret file) appears in no output:
stdout, stderr, a Parquet table's ``error`` column or any file the run wrote. Classes that are
not user mistakes have their own criterion, named in the table:

* ``row``: a scene-list entry whose file is regular but not a scene fails its own row (exit 0,
  one ``failed`` row whose error names the file), the batch's other rows run;
* ``quiet``: a valid run exits 0 (3 for a simulation that did not hold) with nothing on
  stderr (no numpy RuntimeWarning, no Rerun WARN line);
* ``kill``: SIGKILL at a seeded moment of ``analyze``/``simulate --record`` leaves either no
  file or a complete recording under the final name (rerun reads it back);
* ``clean``: a run after a killed write removes the killed writer's ``.NAME.tmp-PID``;
* ``symlink``: ``--record`` through a symlink leaves the link's target unchanged.

    python bench/probe_untrusted.py [CLASS ...]
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "bench"))
from _probe_cases import build_cases  # noqa: E402
from _probe_run import Servers, check  # noqa: E402


def main(only: list[str]) -> int:
    os.environ["PYTHONPATH"] = f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"
    table: dict[str, list[int | float | str]] = {}
    failures: list[str] = []
    with tempfile.TemporaryDirectory() as tmp, Servers() as servers:
        cases = build_cases(Path(tmp), servers)
        for case in cases:
            if only and case.klass not in only:
                continue
            ok, why, wall, mb = check(case, Path(tmp))
            row = table.setdefault(case.klass, [0, 0, 0.0, 0.0, case.criterion])
            row[0] = int(row[0]) + 1
            row[1] = int(row[1]) + int(ok)
            row[2], row[3] = max(float(row[2]), wall), max(float(row[3]), mb)
            mark = "ok  " if ok else "FAIL"
            print(f"{mark} {case.klass:<22} {case.name:<48} {wall:5.2f} s {mb:6.0f} MB {why}")
            sys.stdout.flush()
            if not ok:
                failures.append(f"{case.klass}/{case.name}: {why}")
    print()
    print(f"{'class':<24}{'criterion':<10}{'cases':>6}{'pass':>6}{'max s':>8}{'max MB':>8}")
    tot = [0, 0, 0.0, 0.0]
    for k, (n, p, t, m, crit) in table.items():
        print(f"{k:<24}{crit!s:<10}{n:>6}{p:>6}{float(t):>8.2f}{float(m):>8.0f}")
        tot = [tot[0] + int(n), tot[1] + int(p), max(tot[2], float(t)), max(tot[3], float(m))]
    print(f"{'all':<24}{'':<10}{tot[0]:>6}{tot[1]:>6}{tot[2]:>8.2f}{tot[3]:>8.0f}")
    for f in failures:
        print("failed:", f)
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
