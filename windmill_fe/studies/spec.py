"""Study files: YAML schema, located validation and case generation.

A study file (``docs/studies.md``) names a base model, the parameters varied (YAML paths as
``--set`` takes them) and the analyses run per case::

    name: friction_gap
    model: jeffcott_4dof            # shipped name, or a path relative to the study file
    set: ["elements[3].law=linear"]  # fixed overrides of every case (optional)
    parameters:                      # blocks combined as a Cartesian product
      grid:
        elements[3].mu: [0.05, 0.1, 0.2]
        elements[3].clearance: {from: 1.5, to: 2.5, n: 3}
      zip:  {PATH: [...], PATH2: [...]}           # equal lengths, varied together
      list: [{PATH: v, PATH2: w}, ...]            # explicit cases (quote keys with [ ])
      sample: {method: lhs | sobol | random, n: 16, seed: 1,
               ranges: {PATH: [lo, hi]}, log: [PATH]}   # scipy.stats.qmc
    analysis:                        # any of (options: docs/studies.md)
      continuation: {method: hbm, from: 0.5, to: 2.0, harmonics: 3}
      modal: {speed: 0, modes: 6}
      campbell: {speeds: [0, 3, 31], modes: 6}
      search: {speeds: [1.0, 1.5], starts: 10}
      time: {speed: 1.0, revolutions: 100} | {from: 0.5, to: 2, accel: 0.01}
    extract: [max_amplitude, contact_range, folds, first_unstable_speed, whirl, subharmonic]

Every problem is reported together as one :class:`~windmill_fe.errors.ModelError`, each
``file:line:column: yaml.path: message`` (the machinery of :mod:`windmill_fe.io`); a case whose
parameter values make the model invalid is reported at the parameter's line.
"""
from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from windmill_fe.errors import ModelError, Problem
from windmill_fe.io.overrides import parse_override
from windmill_fe.io.units import UnitError, to_si
from windmill_fe.io.yamlnodes import INVALID, LocatedProblem, Locator, compose_located, format_path

TOP_KEYS = ("name", "description", "model", "set", "parameters", "analysis", "extract")
PARAMETER_BLOCKS = ("grid", "zip", "list", "sample")
SAMPLE_METHODS = ("lhs", "sobol", "halton", "random")

#: options of each analysis: key -> (kind, default); kind 'speed' takes units ('3000 rpm')
ANALYSES: dict[str, dict[str, tuple[str, Any]]] = {
    "modal": {"speed": ("speed", 0.0), "modes": ("int", 6)},
    "campbell": {"speeds": ("speeds", None), "modes": ("int", 6),
                 "orders": ("floats", [1.0])},
    "continuation": {"method": ("method", "hbm"), "from": ("speed", None),
                     "to": ("speed", None), "harmonics": ("int", None),
                     "subharmonic": ("int", 1), "stability": ("bool", True),
                     "max_points": ("int", 1000), "ds": ("float", None),
                     "ds_max": ("float", None), "steps": ("int", 128),
                     "segments": ("int", 4)},
    "search": {"speeds": ("speeds", None), "starts": ("int", 20), "seed": ("int", 0),
               "spread": ("float", 1.0), "harmonics": ("int", None),
               "subharmonic": ("int", 1), "stability": ("bool", True)},
    "time": {"speed": ("speed", None), "from": ("speed", None), "to": ("speed", None),
             "accel": ("float", None), "revolutions": ("float", 100.0),
             "method": ("str", None), "rtol": ("float", 1e-4), "atol": ("float", 1e-6),
             "samples_per_rev": ("int", 64), "tail": ("float", 0.25)},
}
REQUIRED = {"continuation": ("from", "to"), "search": ("speeds",), "campbell": ("speeds",)}

#: extraction functions (windmill_fe.studies.extract) and the analyses that provide them
EXTRACTORS = {
    "max_amplitude": ("continuation", "time", "search"),
    "contact_range": ("continuation", "time"),
    "folds": ("continuation",),
    "first_unstable_speed": ("continuation",),
    "whirl": ("time", "modal"),
    "stability": ("time",),
    "subharmonic": ("time",),
    "frequencies": ("modal",),
    "critical_speeds": ("campbell",),
    "solutions": ("search",),
}


@dataclass(frozen=True)
class Parameter:
    """A varied value: its ``--set`` path text and where the study file defines it."""

    path: str
    where: tuple  # path inside the study file (for located errors)


@dataclass
class Study:
    """A validated study: base model, fixed overrides, the cases, analyses and extractors.

    ``cases`` is a list of {parameter path: value} in a fixed order; ``key(i)`` the file name
    (hash) of case i; ``hash`` the hash of the whole study file (its content, not its path).
    """

    name: str
    model: str                     # resolved path or shipped name
    model_text: str                # the base model's YAML text (hashed)
    fixed: list[str]
    parameters: list[Parameter]
    cases: list[dict]
    analysis: dict
    extract: list[str]
    source: str
    hash: str
    locator: Locator | None = field(default=None, repr=False)

    @property
    def parameter_names(self) -> list[str]:
        return [p.path for p in self.parameters]

    def overrides(self, i: int) -> list[str]:
        """The ``--set`` expressions of case i (fixed ones first)."""
        return self.fixed + [f"{k}={_yaml_scalar(v)}" for k, v in self.cases[i].items()]

    def key(self, i: int) -> str:
        """Case file name: a hash of the base model, the analysis and the case's values."""
        doc = {"model": hashlib.sha256(self.model_text.encode()).hexdigest(),
               "fixed": self.fixed, "analysis": self.analysis, "extract": self.extract,
               "case": self.cases[i]}
        return hashlib.sha256(_canonical(doc).encode()).hexdigest()[:20]

    def case_spec(self, i: int) -> dict:
        """Everything a worker needs to run case i (picklable, plain values)."""
        return {"key": self.key(i), "index": i, "model_text": self.model_text,
                "model_name": self.model, "overrides": self.overrides(i),
                "parameters": dict(self.cases[i]), "analysis": self.analysis,
                "extract": self.extract}


def _canonical(doc) -> str:
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), default=float)


def _yaml_scalar(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)  # a quoted YAML flow scalar
    return json.dumps(v)


# ----------------------------------------------------------------------------- validation

class _Checker:
    def __init__(self, locator: Locator):
        self.loc = locator
        self.problems: list[Problem] = []

    def bad(self, path, message, at_key=False):
        self.problems.append(self.loc.problem(tuple(path), message, at_key=at_key))

    def mapping(self, value, path, what) -> dict | None:
        if not isinstance(value, dict):
            self.bad(path, f"{what} must be a mapping, found {_describe(value)}")
            return None
        return value

    def keys(self, d, path, allowed, what):
        for k in d:
            if k not in allowed:
                import difflib
                close = difflib.get_close_matches(str(k), allowed, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                self.bad(tuple(path) + (k,), f"unknown key {k!r} in {what}{hint}; allowed: "
                         f"{', '.join(allowed)}", at_key=True)


def _describe(v) -> str:
    from windmill_fe.io.units import describe
    return describe(v)


def _number(ck, v, path, kind):
    """A validated option value of ``kind`` (or INVALID after reporting it)."""
    try:
        if kind == "speed":
            return float(to_si(v, "speed"))
        if kind == "float":
            return float(to_si(v))
        if kind == "int":
            if isinstance(v, bool) or not isinstance(v, int):
                raise UnitError(f"expected an integer, found {_describe(v)}")
            return int(v)
        if kind == "bool":
            if not isinstance(v, bool):
                raise UnitError(f"expected true or false, found {_describe(v)}")
            return v
        if kind == "str":
            if not isinstance(v, str):
                raise UnitError(f"expected a string, found {_describe(v)}")
            return v
        if kind == "method":
            if v not in ("hbm", "shooting"):
                raise UnitError(f"expected 'hbm' or 'shooting', found {_describe(v)}")
            return v
        if kind == "floats":
            if not isinstance(v, list) or not v:
                raise UnitError(f"expected a non-empty list of numbers, found {_describe(v)}")
            return [float(to_si(x)) for x in v]
        if kind == "speeds":
            return _speeds(v)
    except UnitError as exc:
        ck.bad(path, str(exc))
        return INVALID
    raise AssertionError(kind)


def _speeds(v) -> list[float]:
    """A list of speeds, or {from, to, n}."""
    if isinstance(v, dict):
        return _range(v, "speed")
    if isinstance(v, (int, float, str)) and not isinstance(v, bool):
        return [float(to_si(v, "speed"))]
    if not isinstance(v, list) or not v:
        raise UnitError(f"expected a list of speeds or {{from, to, n}}, found {_describe(v)}")
    return [float(to_si(x, "speed")) for x in v]


def _range(v: dict, kind=None) -> list[float]:
    extra = set(v) - {"from", "to", "n", "log"}
    if extra or not {"from", "to", "n"} <= set(v):
        raise UnitError("a range is {from: A, to: B, n: N[, log: true]}, found keys "
                        f"{', '.join(map(str, v)) or 'none'}")
    a, b, n = to_si(v["from"], kind), to_si(v["to"], kind), v["n"]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise UnitError(f"n must be a positive integer, found {_describe(n)}")
    if v.get("log", False):
        if a <= 0 or b <= 0:
            raise UnitError("a log range needs positive from and to")
        return np.geomspace(a, b, n).tolist()
    return np.linspace(a, b, n).tolist()


def _values(ck, v, path) -> list | None:
    """The values of one grid / zip parameter: a list of YAML scalars or {from, to, n}."""
    try:
        if isinstance(v, dict):
            return _range(v)
        if isinstance(v, list) and v:
            for j, x in enumerate(v):
                if isinstance(x, (dict, list)) or x is None:
                    ck.bad(tuple(path) + (j,), f"a parameter value must be a scalar, found "
                           f"{_describe(x)}")
                    return None
            return list(v)
        raise UnitError(f"expected a non-empty list of values or {{from, to, n}}, found "
                        f"{_describe(v)}")
    except UnitError as exc:
        ck.bad(path, str(exc))
        return None


def _param_path(ck, text, path) -> str | None:
    try:
        parse_override(f"{text}=0")
    except ValueError as exc:
        ck.bad(path, f"not a YAML path of the model: {exc}", at_key=True)
        return None
    return str(text).strip()


def _block_cases(ck, kind, block, path, params) -> list[dict] | None:
    """The cases of one parameters block (a list of {path: value})."""
    if kind in ("grid", "zip"):
        d = ck.mapping(block, path, f"parameters.{kind}")
        if not d:
            if d is not None:
                ck.bad(path, f"parameters.{kind} is empty")
            return None
        names, columns = [], []
        for name, vals in d.items():
            p = _param_path(ck, name, tuple(path) + (name,))
            vs = _values(ck, vals, tuple(path) + (name,))
            if p is None or vs is None:
                return None
            names.append(p)
            columns.append(vs)
            params.append(Parameter(p, tuple(path) + (name,)))
        if kind == "grid":
            return [dict(zip(names, combo)) for combo in itertools.product(*columns)]
        lengths = {len(c) for c in columns}
        if len(lengths) > 1:
            ck.bad(path, "zip lists must have equal lengths, found "
                   + ", ".join(f"{n}: {len(c)}" for n, c in zip(names, columns)))
            return None
        return [dict(zip(names, combo)) for combo in zip(*columns)]
    if kind == "list":
        if not isinstance(block, list) or not block:
            ck.bad(path, f"parameters.list must be a non-empty list of {{PATH: value}}, found "
                   f"{_describe(block)}")
            return None
        cases, names = [], None
        for j, entry in enumerate(block):
            e = ck.mapping(entry, tuple(path) + (j,), "a list case")
            if e is None:
                return None
            these = []
            for name, val in e.items():
                p = _param_path(ck, name, tuple(path) + (j, name))
                if p is None:
                    return None
                if isinstance(val, (dict, list)) or val is None:
                    ck.bad(tuple(path) + (j, name), f"a parameter value must be a scalar, "
                           f"found {_describe(val)}")
                    return None
                these.append(p)
            if names is None:
                names = these
                params.extend(Parameter(p, tuple(path) + (0, k)) for p, k in zip(these, e))
            elif set(these) != set(names):
                ck.bad(tuple(path) + (j,), f"every list case must set the same paths "
                       f"({', '.join(names)}), this one sets {', '.join(these)}")
                return None
            cases.append({p: v for p, v in zip(these, e.values())})
        return cases
    # sample
    d = ck.mapping(block, path, "parameters.sample")
    if d is None:
        return None
    ck.keys(d, path, ("method", "n", "seed", "ranges", "log"), "parameters.sample")
    method = d.get("method", "lhs")
    if method not in SAMPLE_METHODS:
        ck.bad(tuple(path) + ("method",), f"expected one of {', '.join(SAMPLE_METHODS)}, "
               f"found {_describe(method)}")
        return None
    n, seed = d.get("n"), d.get("seed", 0)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        ck.bad(tuple(path) + ("n",), f"n (number of samples) must be a positive integer, found "
               f"{_describe(n)}")
        return None
    if isinstance(seed, bool) or not isinstance(seed, int):
        ck.bad(tuple(path) + ("seed",), f"seed must be an integer, found {_describe(seed)}")
        return None
    ranges = ck.mapping(d.get("ranges"), tuple(path) + ("ranges",), "parameters.sample.ranges")
    if not ranges:
        if ranges is not None:
            ck.bad(tuple(path) + ("ranges",), "parameters.sample.ranges is empty")
        return None
    log = d.get("log", [])
    if not isinstance(log, list) or any(x not in ranges for x in log):
        ck.bad(tuple(path) + ("log",), "log must list paths of ranges")
        return None
    names, lo, hi = [], [], []
    for name, r in ranges.items():
        rp = tuple(path) + ("ranges", name)
        p = _param_path(ck, name, rp)
        if p is None:
            return None
        try:
            if not isinstance(r, list) or len(r) != 2:
                raise UnitError(f"expected [low, high], found {_describe(r)}")
            a, b = float(to_si(r[0])), float(to_si(r[1]))
        except UnitError as exc:
            ck.bad(rp, str(exc))
            return None
        if not a < b or (name in log and a <= 0):
            ck.bad(rp, f"expected low < high{' and low > 0 (log)' if name in log else ''}, "
                   f"found [{a:g}, {b:g}]")
            return None
        names.append(p)
        lo.append(np.log(a) if name in log else a)
        hi.append(np.log(b) if name in log else b)
        params.append(Parameter(p, rp))
    u = unit_samples(method, n, len(names), seed)
    x = np.asarray(lo) + u * (np.asarray(hi) - np.asarray(lo))
    for k, name in enumerate(ranges):
        if name in log:
            x[:, k] = np.exp(x[:, k])
    return [dict(zip(names, map(float, row))) for row in x]


def unit_samples(method: str, n: int, d: int, seed: int) -> np.ndarray:
    """(n, d) samples in the unit cube: scipy.stats.qmc Latin hypercube / Sobol / Halton
    (scrambled, seeded) or plain uniform random numbers."""
    from scipy.stats import qmc
    if method == "random":
        return np.random.default_rng(seed).random((n, d))
    if method == "lhs":
        return qmc.LatinHypercube(d=d, seed=seed).random(n)
    if method == "sobol":
        return qmc.Sobol(d=d, scramble=True, seed=seed).random(n)
    return qmc.Halton(d=d, scramble=True, seed=seed).random(n)


def _analysis(ck, value, path) -> dict:
    d = ck.mapping(value, path, "analysis")
    out: dict = {}
    if d is None:
        return out
    if not d:
        ck.bad(path, f"analysis is empty: give one or more of {', '.join(ANALYSES)}")
    ck.keys(d, path, tuple(ANALYSES), "analysis")
    for kind, opts in d.items():
        if kind not in ANALYSES:
            continue
        p = tuple(path) + (kind,)
        opts = {} if opts is None else opts
        o = ck.mapping(opts, p, f"analysis.{kind}")
        if o is None:
            continue
        schema = ANALYSES[kind]
        ck.keys(o, p, tuple(schema), f"analysis.{kind}")
        res = {}
        for key, (k, default) in schema.items():
            if key in o:
                res[key] = _number(ck, o[key], p + (key,), k)
            else:
                res[key] = default
        for key in REQUIRED.get(kind, ()):
            if key not in o:
                ck.bad(p, f"analysis.{kind} needs {key!r}")
        if kind == "time":
            steady, ramp = "speed" in o, {"from", "to", "accel"} & set(o)
            if steady == bool(ramp) or (ramp and ramp != {"from", "to", "accel"}):
                ck.bad(p, "analysis.time needs either speed (constant speed) or from, to and "
                       "accel (run-up / run-down)")
        out[kind] = res
    return out


def load_study(path_or_text, *, text: str | None = None) -> Study:
    """Read and validate a study file (a path, or YAML text with ``text=``): a :class:`Study`
    with every case generated and every case's model checked; ModelError listing every
    problem (located) otherwise."""
    from windmill_fe import io
    if text is None:
        p = Path(path_or_text)
        if not p.is_file():
            raise ModelError(LocatedProblem("cannot read the study file: "
                                            + ("is a directory" if p.is_dir() else
                                               "no such file"), file=str(p)))
        try:
            text = p.read_text(encoding="utf-8-sig")
        except (OSError, UnicodeDecodeError) as exc:
            raise ModelError(LocatedProblem(f"cannot read the study file: {exc}",
                                            file=str(p))) from None
        label, base = str(p), p.parent
    else:
        label, base = str(path_or_text or "<string>"), Path.cwd()
    tree, locator, problems = compose_located(text, label)
    if tree is INVALID:
        raise ModelError(problems)
    ck = _Checker(locator)
    ck.problems.extend(problems)
    d = ck.mapping(tree, (), "a study file")
    if d is None:
        raise ModelError(ck.problems)
    ck.keys(d, (), TOP_KEYS, "the study file")
    for key in ("model", "parameters", "analysis"):
        if key not in d:
            ck.bad((), f"missing required key {key!r}")
    name = d.get("name", Path(label).stem if text is None or path_or_text else "study")
    if not isinstance(name, str):
        ck.bad(("name",), f"name must be a string, found {_describe(name)}")
        name = "study"
    # base model
    model_ref, model_text = None, ""
    if "model" in d:
        m = d["model"]
        if not isinstance(m, str) or not m.strip():
            ck.bad(("model",), f"model must be a shipped model name or a file path, found "
                   f"{_describe(m)}")
        else:
            cand = base / m
            if cand.is_file():
                model_ref = str(cand)
            elif io.shipped_model_path(m) is not None:
                model_ref = str(io.shipped_model_path(m))
            else:
                ck.bad(("model",), f"no model file {str(cand)!r} and no shipped model {m!r} "
                       f"(shipped: {', '.join(io.shipped_models())})")
            if model_ref:
                model_text = Path(model_ref).read_text(encoding="utf-8-sig")
    fixed = d.get("set", []) or []
    if isinstance(fixed, str):
        fixed = [fixed]
    if not isinstance(fixed, list) or not all(isinstance(s, str) for s in fixed):
        ck.bad(("set",), "set must be a list of PATH=VALUE strings")
        fixed = []
    # parameters -> cases
    params: list[Parameter] = []
    cases: list[dict] = [{}]
    pblock = ck.mapping(d.get("parameters", {}), ("parameters",), "parameters") \
        if "parameters" in d else None
    if pblock is not None:
        if not pblock:
            ck.bad(("parameters",), f"parameters is empty: give one of "
                   f"{', '.join(PARAMETER_BLOCKS)}")
        ck.keys(pblock, ("parameters",), PARAMETER_BLOCKS, "parameters")
        for kind, block in pblock.items():
            if kind not in PARAMETER_BLOCKS:
                continue
            got = _block_cases(ck, kind, block, ("parameters", kind), params)
            if got is None:
                cases = []
                continue
            cases = [{**a, **b} for a in cases for b in got]
    seen = {}
    for prm in params:
        if prm.path in seen:
            ck.bad(prm.where, f"parameter {prm.path!r} is varied twice (also at "
                   f"{format_path(seen[prm.path])})", at_key=True)
        seen[prm.path] = prm.where
    analysis = _analysis(ck, d.get("analysis"), ("analysis",)) if "analysis" in d else {}
    # extraction
    default_ex = [e for e, needs in EXTRACTORS.items() if set(needs) & set(analysis)]
    extract = d.get("extract", default_ex)
    if not isinstance(extract, list) or not all(isinstance(e, str) for e in extract):
        ck.bad(("extract",), f"extract must be a list of names ({', '.join(EXTRACTORS)})")
        extract = default_ex
    for j, e in enumerate(extract):
        if e not in EXTRACTORS:
            ck.bad(("extract", j), f"unknown extraction {e!r}; known: {', '.join(EXTRACTORS)}")
        elif not set(EXTRACTORS[e]) & set(analysis):
            ck.bad(("extract", j), f"{e!r} needs one of the analyses "
                   f"{', '.join(EXTRACTORS[e])}")
    if ck.problems:
        raise ModelError(ck.problems)
    study = Study(name=name, model=model_ref, model_text=model_text, fixed=list(fixed),
                  parameters=params, cases=cases, analysis=analysis, extract=list(extract),
                  source=label, hash=hashlib.sha256(text.encode()).hexdigest(),
                  locator=locator)
    _check_models(study, ck)
    if ck.problems:
        raise ModelError(ck.problems)
    return study


def _check_models(study: Study, ck: _Checker) -> None:
    """Load the base model with every case's overrides (cheap next to any analysis) so that
    a bad path or value is reported before anything runs, at the parameter's line."""
    from windmill_fe import io
    where = {p.path: p.where for p in study.parameters}
    try:
        io.load_model(study.model, overrides=study.fixed or None, text=study.model_text)
    except ModelError as exc:
        for p in exc.problems:
            ck.bad(("set",) if study.fixed else ("model",), f"base model {study.model}: {p}")
        return
    reported = set()
    for i, case in enumerate(study.cases):
        try:
            io.load_model(study.model, overrides=study.overrides(i), text=study.model_text)
        except ModelError as exc:
            for p in exc.problems:
                text = str(p)
                path = next((k for k in case if f"--set {k}" in text), None)
                msg = p.message
                if (path, msg) in reported:
                    continue
                reported.add((path, msg))
                ck.bad(where.get(path, ("parameters",)),
                       f"case {i} ({', '.join(f'{k}={v}' for k, v in case.items())}): {msg}",
                       at_key=True)
            if len(reported) >= 10:
                return


__all__ = ["Study", "Parameter", "load_study", "unit_samples", "ANALYSES", "EXTRACTORS",
           "PARAMETER_BLOCKS"]
