"""scipy's least_squares on omnisim's calibration problem, for the calibration bench
(issue 31 item 5: the fit's model evaluations against scipy's on the same problem).

The bench starts this with pipes. It sends one JSON line {"x0", "lower", "upper",
"x_scale"}; then for every residual evaluation this script writes {"x": [...]} and reads
{"r": [...]} (or {"r": null} where the model failed: counted as a very large residual).
At the end it writes {"done": true, "x", "nfev", "njev", "calls", "status", "message"}.
`calls` counts every evaluation, the finite-difference Jacobian's included (scipy's
`nfev` leaves those out).
"""

import json
import sys

import numpy as np
from scipy.optimize import least_squares


def main():
    setup = json.loads(sys.stdin.readline())
    calls = 0
    size = None

    def fun(x):
        nonlocal calls, size
        calls += 1
        sys.stdout.write(json.dumps({"x": [float(v) for v in x]}) + "\n")
        sys.stdout.flush()
        r = json.loads(sys.stdin.readline())["r"]
        if r is None:
            return np.full(size or 1, 1e6)
        size = len(r)
        return np.asarray(r, dtype=float)

    result = least_squares(
        fun,
        np.asarray(setup["x0"], dtype=float),
        bounds=(np.asarray(setup["lower"]), np.asarray(setup["upper"])),
        method="trf",
        jac="2-point",
        x_scale=setup["x_scale"],
        ftol=1e-8,
        xtol=1e-8,
        gtol=1e-8,
    )
    sys.stdout.write(
        json.dumps(
            {
                "done": True,
                "x": [float(v) for v in result.x],
                "nfev": int(result.nfev),
                "njev": int(result.njev or 0),
                "calls": calls,
                "status": int(result.status),
                "message": str(result.message),
            }
        )
        + "\n"
    )
    sys.stdout.flush()


if __name__ == "__main__":
    main()
