#!/usr/bin/env python3
"""Does footstep control's filtered CoM agree with the measurement after each exchange?

Reads `walk --csv` / `push --csv` logs (columns by header name: time, support, com_x,
filtered_x, amp_x) and prints, per log, over the steps after --after seconds:
- steps: estimated steps (between two changes of `support`);
- flipping: steps in which the sagittal amplitude A_x is both above +0.3 and below -0.3;
- |filtered - measured| x: the mean gap between the filter's model CoM (`filtered_x`)
  and the measurement (`com_x`), m, in the first 50 ms after the estimated exchange and
  from 150 ms on;
- other sign: steps whose second tick has the model and the measurement on opposite
  sides of the new support foot (|com_x| > 1 cm).
Python 3 standard library only. Usage: scripts/step-consistency.py [--after S] LOG.csv ...
"""
import csv
import sys


def main(argv):
    after = 5.0
    if len(argv) >= 2 and argv[0] == "--after":
        after = float(argv[1])
        argv = argv[2:]
    if not argv:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    for path in argv:
        with open(path, newline="") as f:
            rows = [
                {k: float(r[k]) for k in ("time", "support", "com_x", "filtered_x", "amp_x")}
                for r in csv.DictReader(f)
            ]
        rows = [r for r in rows if r["time"] > after]
        starts = [i for i in range(1, len(rows)) if rows[i]["support"] != rows[i - 1]["support"]]
        steps = flipping = other_sign = 0
        early, late = [], []
        for a, b in zip(starts, starts[1:]):
            step = rows[a:b]
            steps += 1
            amp = [r["amp_x"] for r in step]
            flipping += max(amp) > 0.3 and min(amp) < -0.3
            t0 = step[0]["time"]
            for r in step:
                gap = abs(r["filtered_x"] - r["com_x"])
                if r["time"] - t0 < 0.05:
                    early.append(gap)
                elif r["time"] - t0 >= 0.15:
                    late.append(gap)
            if len(step) > 1:
                r = step[1]
                other_sign += abs(r["com_x"]) > 0.01 and (r["filtered_x"] > 0) != (r["com_x"] > 0)
        mean = lambda v: sum(v) / len(v) if v else float("nan")
        print(
            f"{path}: {steps} steps, flipping {flipping}, |filtered - measured| x "
            f"{mean(early):.3f} m (first 50 ms) / {mean(late):.3f} m (from 150 ms), "
            f"other sign {other_sign}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
