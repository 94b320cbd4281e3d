"""Random, valid fuzzy inference systems for property tests."""

from __future__ import annotations

import numpy as np

from fuzzydrive.fuzzy import FIS, MembershipFunction, Rule, Variable

KINDS = (
    "trimf", "trapmf", "gaussmf", "gauss2mf", "gbellmf", "sigmf", "dsigmf", "psigmf",
    "smf", "zmf", "pimf",
)  # fmt: skip


def random_mf(
    rng: np.random.Generator, lo: float, hi: float, kind: str, name: str
) -> MembershipFunction:
    span = hi - lo
    pts = sorted(rng.uniform(lo - 0.2 * span, hi + 0.2 * span, 4).tolist())
    width = float(rng.uniform(0.05, 0.5) * span)
    center = float(rng.uniform(lo, hi))
    slope = float(rng.uniform(2, 20) / span) * (1 if rng.random() < 0.5 else -1)
    if kind == "trimf":
        p: tuple[float, ...] = tuple(pts[:3])
    elif kind in ("trapmf", "pimf"):
        p = tuple(pts)
    elif kind == "gaussmf":
        p = (width, center)
    elif kind == "gauss2mf":
        p = (width, pts[1], float(rng.uniform(0.05, 0.5) * span), pts[2])
    elif kind == "gbellmf":
        p = (width, float(rng.uniform(0.5, 4)), center)
    elif kind == "sigmf":
        p = (slope, center)
    elif kind in ("dsigmf", "psigmf"):
        p = (abs(slope), pts[1], abs(slope) * (1 if kind == "dsigmf" else -1), pts[2])
    elif kind in ("smf", "zmf"):
        p = (pts[1], pts[2])
    else:
        raise ValueError(kind)
    return MembershipFunction(name, kind, p)


def random_variable(
    rng: np.random.Generator, name: str, nmf: int, kinds: tuple[str, ...]
) -> Variable:
    lo = float(rng.uniform(-10, 10))
    hi = lo + float(rng.uniform(0.5, 20))
    mfs = tuple(random_mf(rng, lo, hi, str(rng.choice(kinds)), f"{name}{j}") for j in range(nmf))
    return Variable(name, (lo, hi), mfs)


def random_fis(
    rng: np.random.Generator,
    *,
    sugeno: bool = False,
    and_method: str = "min",
    or_method: str = "max",
    imp_method: str = "min",
    agg_method: str = "max",
    defuzz_method: str = "centroid",
    kinds: tuple[str, ...] = KINDS,
) -> FIS:
    nin = int(rng.integers(1, 4))
    nout = int(rng.integers(1, 3))
    inputs = tuple(
        random_variable(rng, f"in{i}", int(rng.integers(2, 5)), kinds) for i in range(nin)
    )
    if sugeno:
        outs = []
        for o in range(nout):
            mfs = []
            for j in range(int(rng.integers(2, 5))):
                if rng.random() < 0.5:
                    mfs.append(MembershipFunction(f"c{j}", "constant", (float(rng.normal(0, 5)),)))
                else:
                    coeffs = tuple(float(v) for v in rng.normal(0, 2, nin + 1))
                    mfs.append(MembershipFunction(f"l{j}", "linear", coeffs))
            outs.append(Variable(f"out{o}", (-20.0, 20.0), tuple(mfs)))
        outputs = tuple(outs)
    else:
        outputs = tuple(
            random_variable(rng, f"out{o}", int(rng.integers(2, 5)), kinds) for o in range(nout)
        )
    rules = []
    for _ in range(int(rng.integers(1, 9))):
        ante = []
        for var in inputs:
            k = int(rng.integers(0, len(var.mfs) + 1))
            if k and rng.random() < 0.2:
                k = -k
            ante.append(k)
        if all(a == 0 for a in ante):
            ante[0] = 1
        cons = []
        for var in outputs:
            k = int(rng.integers(0, len(var.mfs) + 1))
            if k == 0 and rng.random() < 0.7:
                k = 1
            if k and not sugeno and rng.random() < 0.15:
                k = -k
            cons.append(k)
        weight = 1.0 if rng.random() < 0.5 else float(rng.uniform(0, 1))
        rules.append(Rule(tuple(ante), tuple(cons), weight, int(rng.integers(1, 3))))
    return FIS(
        "random", "sugeno" if sugeno else "mamdani", inputs, outputs, tuple(rules),
        and_method=and_method, or_method=or_method,
        imp_method="prod" if sugeno else imp_method,
        agg_method="sum" if sugeno else agg_method,
        defuzz_method=defuzz_method,
    )  # fmt: skip


def random_inputs(rng: np.random.Generator, fis: FIS, n: int) -> np.ndarray:
    """Inputs mostly in range, some outside (to exercise clipping)."""
    cols = []
    for var in fis.inputs:
        lo, hi = var.range
        span = hi - lo
        cols.append(rng.uniform(lo - 0.15 * span, hi + 0.15 * span, n))
    return np.stack(cols, axis=1)
