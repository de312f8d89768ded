#!/usr/bin/env python3
"""A plant in its own process, controlled by `ngrc serve` over a pipe.

This script plays the Henon map (Sec. VI B of the paper)

    x' = 1 - 1.4 x^2 + y + u,    y' = 0.3 x,

as a stand-in for hardware: it starts at P_U1 (the first fixed point), sends
each state to `ngrc serve --target fixed:2 --gain 0.9` as one line "x y",
reads u from the answer line, and applies it. It prints the first iteration
at which the relative error |x_i - x*_2| / |x*_2| is below 1 % (48, as
`ngrc control --target fixed:2 --start fixed:1 --gain 0.9` finds in-process).

Usage: henon_plant.py [NGRC]    (NGRC: the ngrc binary, default "ngrc" on PATH)

Python's repr() of a float is the shortest text that reads back to the same
double, and ngrc's answers are too, so the numbers cross the pipe exactly.
"""
import math
import subprocess
import sys
import tempfile
from pathlib import Path

A, B = 1.4, 0.3


def fixed_points():
    """The two fixed points of the uncontrolled map: x = 1 - a x^2 + b x."""
    # a x^2 + (1 - b) x - 1 = 0; P_U1 is the one with x > 0 (as `ngrc orbits` lists them).
    root = math.sqrt((1 - B) ** 2 + 4 * A)
    xs = [(-(1 - B) + root) / (2 * A), (-(1 - B) - root) / (2 * A)]
    return [(x, B * x) for x in xs]


def main():
    ngrc = sys.argv[1] if len(sys.argv) > 1 else "ngrc"
    with tempfile.TemporaryDirectory(prefix="ngrc-serve-example-") as tmp:
        model = Path(tmp) / "m.json"
        # The paper's model: Henon, 10 training points, sigma_u = 0.1, alpha = 0.
        subprocess.run([ngrc, "train", "--out", str(model)], check=True,
                       stderr=subprocess.DEVNULL)
        (x, y), (x2, _) = fixed_points()
        server = subprocess.Popen(
            [ngrc, "serve", "--model", str(model), "--target", "fixed:2", "--gain", "0.9"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        settled = None
        for i in range(101):
            if settled is None and abs(x - x2) / abs(x2) < 0.01:
                settled = i
            server.stdin.write(f"{x!r} {y!r}\n")  # one measurement per line
            server.stdin.flush()
            u = float(server.stdout.readline())    # one answer per line
            x, y = 1.0 - A * x * x + y + u, B * x
        server.stdin.close()
        if server.wait() != 0:
            sys.exit("ngrc serve failed")
    print(f"P_U1 -> P_U2 with K = 0.9: first below 1% at iteration {settled}.")
    print(f"final state ({x!r}, {y!r})")


if __name__ == "__main__":
    main()
