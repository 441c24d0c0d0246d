"""Updating parameters declared on a model (``PARAMS.yaml``) and applied through element fields.

A parameter is one physical value set on every element it selects::

    parameters:
      - name: E_shaft
        kind: E                      # E | joint_E | density | point_mass | bearing_k |
                                     # joint_k | suspension_k | section
        select: {group: shaft}       # group: | material: | type: | name: | path(s):
        initial: 211e9               # default: the model's current value (same on all targets)
        bounds: [150e9, 260e9]       # default: (0, inf)
        scale: 1e9                   # optimiser scaling [unit of the value]; default |initial|
      - {name: h, kind: section, key: height, select: {type: timoshenko_beam}}

Kinds and the element field they set (SI units):

========================  ===========================================  =========================
kind                      field                                        unit
========================  ===========================================  =========================
E, joint_E                ``material.E`` of the selected elements      Pa
density                   ``material.rho``                             kg/m³
point_mass                ``mass`` (point_mass, disc, suspension)      kg
bearing_k, joint_k        ``k`` (or ``key``: kyy, kzz, k_tilt, kxx)    N/m (N m/rad for k_tilt)
suspension_k              ``key``: kx, ky or kz                        N/m
section                   ``key``: outer_diameter, inner_diameter,     m
                          width or height
========================  ===========================================  =========================

The material kinds give the selected elements a copy of their material with the new value (the
model's other elements keep theirs); :meth:`ParameterSet.write_back` mirrors every change in
the YAML tree (a selected subset of a material's elements gets its own material entry), so the
updated model loads again. Every problem of a parameter file is reported together, located at
``file:line:column`` of its YAML path, in one :class:`~windmill_fe.errors.ModelError`.
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from windmill_fe.errors import ModelError, Problem
from windmill_fe.io.overrides import parse_override
from windmill_fe.io.yamlnodes import INVALID, LocatedProblem, Locator, compose_located
from windmill_fe.model import Model

#: kind -> (default element key, keys allowed with ``key:``)
KINDS: dict[str, tuple[str | None, tuple[str, ...]]] = {
    "E": ("E", ("E",)),
    "joint_E": ("E", ("E",)),
    "density": ("rho", ("rho",)),
    "point_mass": ("mass", ("mass",)),
    "bearing_k": ("k", ("k", "kyy", "kzz", "kxx", "k_tilt")),
    "joint_k": ("k", ("k", "kyy", "kzz", "kxx", "k_tilt")),
    "suspension_k": (None, ("kx", "ky", "kz")),
    "section": (None, ("outer_diameter", "inner_diameter", "width", "height")),
}
MATERIAL_KINDS = ("E", "joint_E", "density")
SELECT_KEYS = ("group", "material", "type", "name", "path", "paths")
PARAM_KEYS = ("name", "kind", "select", "key", "initial", "bounds", "scale")
#: top-level keys of a parameter file
FILE_KEYS = ("parameters", "measurement")
#: keys of the ``measurement:`` section and of one of its channels
MEASUREMENT_KEYS = ("input", "outputs", "hits", "force_window", "exponential_tau")
CHANNEL_KEYS = ("node", "dof", "channel")
_DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")


@dataclass
class UpdateParameter:
    """One updating parameter: ``kind`` sets element field ``key`` of the elements chosen by
    ``select`` (a mapping of one of :data:`SELECT_KEYS`) to one value in [lower, upper]."""

    name: str
    kind: str
    select: dict
    key: str
    initial: float | None = None
    lower: float = 0.0
    upper: float = np.inf
    scale: float | None = None
    where: str = ""  # "file:line:col" of the declaration, for messages

    @property
    def material_kind(self) -> bool:
        return self.kind in MATERIAL_KINDS


def _select_matches(el, sel: dict) -> bool:
    for k, v in sel.items():
        if k == "group" and el.group != v:
            return False
        if k == "type" and el.type_name != v:
            return False
        if k == "name" and el.name != v and not str(el.name).startswith(f"{v}_"):
            return False
        if k == "material":
            mat = el.params.get("material")
            if mat is None or getattr(mat, "name", None) != v:
                return False
        if k in ("path", "paths"):
            paths = [v] if isinstance(v, str) else list(v)
            if getattr(el, "yaml_path", None) not in paths:
                return False
    return True


def _parameter_column(attr: str) -> property:
    """A ParameterSet property: its parameters' ``attr`` as one float array (n_params,)."""
    return property(lambda self: np.array([getattr(p, attr) for p in self.params], float),
                    doc=f"the parameters' {attr} values, (n_params,)")


class ParameterSet:
    """Parameters bound to a model: which elements each sets, current values, apply, write-back.

    ``ParameterSet(params, model)`` checks every parameter against the model (selected
    elements exist and carry the field; initial value, bounds and scale consistent) and raises
    one :class:`ModelError` listing every problem.

    Nothing the caller passes is changed: the set binds copies of ``params`` (the defaults of
    ``initial`` and ``scale`` taken from the model are filled in on the copies, so one parameter
    list binds to several models), and :meth:`apply` returns a new model — the bound model and
    its elements are never written to.
    """

    def __init__(self, params: Sequence[UpdateParameter], model: Model):
        self.params = [dataclasses.replace(p) for p in params]
        self.model = model
        self.targets: list[list[int]] = []  # element indices per parameter
        problems: list[Problem] = []
        names = [p.name for p in self.params]
        for p in self.params:
            if names.count(p.name) > 1:
                problems.append(Problem(f"duplicate parameter name {p.name!r}", path=p.name,
                                        file=p.where or None))
        for p in self.params:
            idx, issues = self._bind(p)
            self.targets.append(idx)
            problems += [Problem(m, path=f"parameter {p.name!r}", file=p.where or None)
                         for m in issues]
        if problems:
            raise ModelError(problems)

    # ------------------------------------------------------------------ binding
    def _bind(self, p: UpdateParameter) -> tuple[list[int], list[str]]:
        issues: list[str] = []
        if p.kind not in KINDS:
            return [], [f"unknown kind {p.kind!r}; expected one of {', '.join(KINDS)}"]
        idx = [i for i, el in enumerate(self.model.elements) if _select_matches(el, p.select)]
        if not idx:
            groups = sorted({str(e.group) for e in self.model.elements if e.group})
            return [], [f"select {p.select} matches no element of model {self.model.name!r} "
                        f"(groups: {', '.join(groups) or 'none'})"]
        values = []
        for i in idx:
            el = self.model.elements[i]
            fields = getattr(type(el), "fields", {})
            if p.material_kind:
                if "material" not in fields or el.params.get("material") is None:
                    issues.append(f"element {el.name!r} ({el.type_name}) has no material; "
                                  f"kind {p.kind} needs one")
                    continue
                values.append(getattr(el.params["material"], p.key))
            else:
                if p.key not in fields:
                    issues.append(f"element {el.name!r} ({el.type_name}) has no key {p.key!r} "
                                  f"(kind {p.kind}); it has: {', '.join(fields)}")
                    continue
                values.append(el.params.get(p.key))
        if issues:
            return idx, issues
        if p.initial is None:
            vals = [v for v in values if v is not None]
            if not vals:
                return idx, [f"no value of {p.key!r} on the selected elements: give initial"]
            if max(vals) - min(vals) > 1e-12 * max(abs(v) for v in vals) or len(vals) < len(values):
                return idx, [f"the selected elements have different values of {p.key!r} "
                             f"({min(vals):g} .. {max(vals):g}): give initial"]
            p.initial = float(vals[0])
        if not np.isfinite(p.initial):
            issues.append(f"initial value {p.initial!r} is not finite")
        if not p.lower < p.upper:
            issues.append(f"bounds [{p.lower:g}, {p.upper:g}]: expected lower < upper")
        elif not p.lower <= p.initial <= p.upper:
            issues.append(f"initial value {p.initial:g} outside the bounds "
                          f"[{p.lower:g}, {p.upper:g}]")
        if p.kind not in ("suspension_k", "bearing_k", "joint_k") and p.lower < 0:
            issues.append(f"lower bound {p.lower:g} < 0: a {p.kind} must be positive")
        if p.scale is None:
            p.scale = abs(p.initial) if p.initial != 0 else 1.0
        if not p.scale > 0:
            issues.append(f"scale {p.scale!r}: expected a positive number")
        return idx, issues

    # ------------------------------------------------------------------ values
    @property
    def names(self) -> list[str]:
        return [p.name for p in self.params]

    initial = _parameter_column("initial")
    lower = _parameter_column("lower")
    upper = _parameter_column("upper")
    scale = _parameter_column("scale")

    def __len__(self) -> int:
        return len(self.params)

    def affected(self, j: int) -> list:
        """The elements parameter ``j`` changes (of the bound model)."""
        return [self.model.elements[i] for i in self.targets[j]]

    def check_values(self, values) -> np.ndarray:
        v = np.asarray(values, float).ravel()
        if v.shape != (len(self.params),):
            raise ValueError(f"expected {len(self.params)} parameter values "
                             f"({', '.join(self.names)}), found {v.size}")
        bad = [f"{p.name}={x:g}" for p, x in zip(self.params, v)
               if not np.isfinite(x) or (p.kind not in ("suspension_k", "bearing_k", "joint_k")
                                         and not x > 0)]
        if bad:
            raise ValueError(f"parameter values out of their physical range: {', '.join(bad)}")
        return v

    def apply(self, values, model: Model | None = None) -> Model:
        """A copy of the model with the parameters set to ``values`` (the bound model and its
        elements are not changed; unaffected elements are shared)."""
        base = self.model if model is None else model
        v = self.check_values(values)
        out = copy.copy(base)
        out.elements = list(base.elements)
        out.materials = dict(base.materials)
        copied: dict[int, Any] = {}
        for p, idx, x in zip(self.params, self.targets, v):
            for i in idx:
                if i not in copied:
                    el = copy.copy(out.elements[i])
                    el.params = dict(el.params)
                    copied[i] = el
                    out.elements[i] = el
                el = copied[i]
                if p.material_kind:
                    el.params["material"] = dataclasses.replace(el.params["material"],
                                                                **{p.key: float(x)})
                else:
                    el.params[p.key] = float(x)
        return out

    def perturbed_elements(self, values, j: int, value_j: float) -> list:
        """Copies of the elements parameter ``j`` selects, with every parameter at ``values``
        except parameter ``j`` at ``value_j`` (element-level derivatives)."""
        v = np.array(values, float)
        v[j] = value_j
        m = self.apply(v)
        return [m.elements[i] for i in self.targets[j]]

    # ------------------------------------------------------------------ YAML write-back
    def write_back(self, values, raw: dict | None = None) -> dict:
        """The model's YAML tree with the parameters set to ``values`` (a new tree).

        Material kinds selected by ``material: X`` change ``materials.X``; otherwise the
        selected YAML entries get a material of their own, ``X_<parameter>``. An entry that
        generates several elements (``chain``/``cells``) must be selected whole."""
        raw = copy.deepcopy(self.model.raw if raw is None else raw)
        if raw is None:
            raise ValueError(f"model {self.model.name!r} has no YAML tree (built in Python?): "
                             "it cannot be written back as YAML")
        v = self.check_values(values)
        entries = raw.get("elements") or []
        problems = []
        for p, idx, x in zip(self.params, self.targets, v):
            paths: dict[str, list[int]] = {}
            for i in idx:
                yp = getattr(self.model.elements[i], "yaml_path", None)
                if yp is None:
                    problems.append(f"parameter {p.name!r}: element "
                                    f"{self.model.elements[i].name!r} has no YAML entry")
                    continue
                paths.setdefault(yp, []).append(i)
            for yp, got in paths.items():
                n_entry = sum(getattr(e, "yaml_path", None) == yp for e in self.model.elements)
                if n_entry != len(got):
                    problems.append(f"parameter {p.name!r} selects {len(got)} of the {n_entry} "
                                    f"elements of {yp}: split that entry to write it back")
            if problems:
                continue
            entry_of = {yp: entries[parse_override(yp + "=0")[0][1]] for yp in paths}
            if p.material_kind:
                if set(p.select) == {"material"}:
                    raw["materials"][p.select["material"]][p.key] = float(x)
                    continue
                for yp, entry in entry_of.items():
                    old = entry["material"]
                    new = f"{old}_{p.name}"
                    mats = raw.setdefault("materials", {})
                    mats[new] = {**copy.deepcopy(mats[old]), p.key: float(x)}
                    entry["material"] = new
            else:
                for entry in entry_of.values():
                    entry[p.key] = float(x)
        if problems:
            raise ValueError("cannot write the updated model back as YAML:\n  "
                             + "\n  ".join(problems))
        return raw


# ---------------------------------------------------------------------- reading PARAMS.yaml

def _num(loc: Locator, path, v, problems, what="a number"):
    """``v`` as a float (YAML number, or a numeric string such as '2e11'), else a located
    problem and INVALID."""
    if not isinstance(v, bool) and isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            pass
    problems.append(loc.problem(path, f"expected {what}, found {v!r}"))
    return INVALID


def _check_keys(loc: Locator, path, mapping: dict, allowed, required, owner, problems):
    """Located problems for the keys of ``mapping`` not in ``allowed`` (with a did-you-mean
    hint; skipped when ``owner`` is None) and for the ``required`` keys it lacks."""
    for k in mapping if owner is not None else ():
        if k not in allowed:
            close = difflib.get_close_matches(str(k), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            problems.append(loc.problem(path + (k,), f"unknown key {k!r}{hint}; {owner} "
                                        f"takes: {', '.join(allowed)}", at_key=True))
    for k in required:
        if k not in mapping:
            problems.append(loc.problem(path, f"missing required key {k!r}"))


def _compose_file(path_or_text, text):
    """(tree, locator, problems) of a parameter file given by path, or of ``text``; an
    unreadable or non-UTF-8 file is a located ModelError (byte offset, line and column)."""
    if text is None and isinstance(path_or_text, str) and "\n" in path_or_text:
        text, label = path_or_text, "<string>"
    elif text is not None:
        label = str(path_or_text) if path_or_text is not None else "<string>"
    else:
        label = str(path_or_text)
        try:
            raw = Path(path_or_text).read_bytes()
        except OSError as exc:
            raise ModelError(LocatedProblem(f"cannot read the parameter file: "
                                            f"{exc.strerror or exc}", file=label)) from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            line = raw.count(b"\n", 0, exc.start) + 1
            col = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
            raise ModelError(LocatedProblem(
                f"not UTF-8 text: byte 0x{raw[exc.start]:02x} at offset {exc.start} cannot be "
                "decoded (a Latin-1 / Windows-1252 file? save it as UTF-8)", file=label,
                line=line, column=col)) from None
    tree, loc, problems = compose_located(text, label)
    if tree is INVALID:
        raise ModelError(problems)
    return tree, loc, problems


def read_parameters(path_or_text, *, text: str | None = None) -> list[UpdateParameter]:
    """Parse a parameter file (see the module docstring) into :class:`UpdateParameter` s.

    Accepts ``parameters: [...]`` or a bare list. Every problem (unknown keys with a hint,
    missing name/kind/select, bad numbers, unknown kind, bad key for a kind) is reported in one
    :class:`ModelError` at ``file:line:column``."""
    tree, loc, problems = _compose_file(path_or_text, text)
    base: tuple = ()
    if isinstance(tree, dict):
        extra = [k for k in tree if k not in FILE_KEYS]
        for k in extra:
            close = difflib.get_close_matches(str(k), FILE_KEYS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            problems.append(loc.problem((k,), f"unknown key {k!r}{hint}; a parameter file has "
                                              "'parameters:' (a list) and optionally "
                                              "'measurement:'", at_key=True))
        tree, base = tree.get("parameters"), ("parameters",)
    if not isinstance(tree, list) or not tree:
        found = type(tree).__name__ if tree is not None else "nothing"
        problems.append(loc.problem(base, f"expected a non-empty list of parameters, found "
                                          f"{found}"))
        raise ModelError(problems)
    out = []
    for i, entry in enumerate(tree):
        p = base + (i,)
        if not isinstance(entry, dict):
            problems.append(loc.problem(p, f"expected a mapping (name, kind, select, ...), "
                                           f"found {entry!r}"))
            continue
        _check_keys(loc, p, entry, PARAM_KEYS, (), "a parameter", problems)
        n0 = len(problems)
        _check_keys(loc, p, entry, PARAM_KEYS, ("name", "kind", "select"), None, problems)
        name, kind = entry.get("name"), entry.get("kind")
        if name is not None and not isinstance(name, str):
            problems.append(loc.problem(p + ("name",), f"expected a name, found {name!r}"))
        if kind is not None and kind not in KINDS:
            close = difflib.get_close_matches(str(kind), KINDS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            problems.append(loc.problem(p + ("kind",), f"unknown kind {kind!r}{hint}; "
                                        f"expected one of {', '.join(KINDS)}"))
            kind = None
        sel = entry.get("select")
        if sel is not None:
            if not isinstance(sel, dict) or not sel:
                problems.append(loc.problem(p + ("select",), f"expected a mapping of "
                                            f"{', '.join(SELECT_KEYS)}, found {sel!r}"))
            else:
                for k in sel:
                    if k not in SELECT_KEYS:
                        problems.append(loc.problem(p + ("select", k), f"unknown selector "
                                        f"{k!r}; expected {', '.join(SELECT_KEYS)}",
                                        at_key=True))
        key = entry.get("key")
        if kind is not None:
            default, allowed = KINDS[kind]
            if key is None:
                key = default
                if key is None:
                    problems.append(loc.problem(p, f"kind {kind} needs key: one of "
                                                   f"{', '.join(allowed)}"))
            elif key not in allowed:
                problems.append(loc.problem(p + ("key",), f"key {key!r} is not a {kind} "
                                            f"field; expected one of {', '.join(allowed)}"))
        init = entry.get("initial")
        init = None if init is None else _num(loc, p + ("initial",), init, problems)
        lower, upper = 0.0, np.inf
        b = entry.get("bounds")
        if b is not None:
            if not isinstance(b, list) or len(b) != 2:
                problems.append(loc.problem(p + ("bounds",), f"expected [lower, upper], "
                                                             f"found {b!r}"))
            else:
                lower = _num(loc, p + ("bounds", 0), b[0], problems)
                upper = _num(loc, p + ("bounds", 1), b[1], problems)
                if lower is not INVALID and upper is not INVALID and not lower < upper:
                    problems.append(loc.problem(p + ("bounds",), f"expected lower < upper, "
                                                f"found [{lower:g}, {upper:g}]"))
        scale = entry.get("scale")
        if scale is not None:
            scale = _num(loc, p + ("scale",), scale, problems, "a positive number")
            if scale is not INVALID and not scale > 0:
                problems.append(loc.problem(p + ("scale",), f"expected a positive number, "
                                                            f"found {scale:g}"))
        if len(problems) > n0:
            continue
        l_ = loc.value(p)
        out.append(UpdateParameter(name=name, kind=kind, select=dict(sel), key=key,
                                   initial=init, lower=lower, upper=upper, scale=scale,
                                   where=f"{l_.file}:{l_.line}:{l_.column}"
                                   if l_.line else l_.file))
    if problems:
        raise ModelError(problems)
    return out


@dataclass(frozen=True)
class MeasuredChannel:
    """Where one measured signal sits on the model: ``node``, ``dof`` ("ux" … "rz" in the
    model's global axes), ``sign`` (+1, or −1 when the sensor / hammer points along −dof),
    and for time data the record's ``channel`` name (matched as
    :meth:`~windmill_fe.updating.time_records.TimeRecord.channel_name`); ``where`` its place in
    the file."""

    node: int
    dof: str
    sign: float = 1.0
    channel: str | None = None
    where: str = ""

    @property
    def label(self) -> tuple:
        return (self.node, self.dof)


@dataclass(frozen=True)
class MeasurementMap:
    """The ``measurement:`` section of a parameter file: the ``input`` (force) and the
    ``outputs`` (responses, in the file's order) as :class:`MeasuredChannel`; for time data
    also ``hits`` (number of impacts, None: one), ``force_window`` and ``exponential_tau``
    [s] (see :func:`~windmill_fe.updating.estimation.estimate_frf`)."""

    input: MeasuredChannel
    outputs: tuple
    hits: int | None = None
    force_window: bool = True
    exponential_tau: float | None = None
    where: str = ""


def _channel(loc, path, entry, problems):
    """One ``{node, dof, channel}`` mapping → MeasuredChannel (dof may carry a sign: -uz)."""
    if not isinstance(entry, dict):
        problems.append(loc.problem(path, f"expected a mapping {{node, dof, channel}}, found "
                                          f"{entry!r}"))
        return None
    n0 = len(problems)
    _check_keys(loc, path, entry, CHANNEL_KEYS, ("node", "dof"), "a channel", problems)
    node, dof, ch = entry.get("node"), entry.get("dof"), entry.get("channel")
    if node is not None and (isinstance(node, bool) or not isinstance(node, int)):
        problems.append(loc.problem(path + ("node",), f"expected a node id (integer), found "
                                                      f"{node!r}"))
    sign = 1.0
    if dof is not None:
        d = str(dof).strip().lower()
        if d[:1] in "+-":
            sign, d = (-1.0 if d[0] == "-" else 1.0), d[1:]
        if d not in _DOF_NAMES:
            problems.append(loc.problem(path + ("dof",), f"expected a DOF {', '.join(_DOF_NAMES)}"
                                        f" (optionally signed, e.g. -uz), found {dof!r}"))
        dof = d
    if ch is not None and not isinstance(ch, str):
        problems.append(loc.problem(path + ("channel",), f"expected a channel name, found "
                                                         f"{ch!r}"))
    if len(problems) > n0:
        return None
    l_ = loc.value(path)
    return MeasuredChannel(int(node), dof, sign, ch,
                           f"{l_.file}:{l_.line}:{l_.column}" if l_.line else l_.file)


def read_measurement(path_or_text, *, text: str | None = None) -> MeasurementMap | None:
    """The ``measurement:`` section of a parameter file (None when there is none)::

        measurement:
          input: {node: 1, dof: uz, channel: force}        # the hammer (force) DOF
          outputs:                                         # one per response, file order
            - {node: 1, dof: -uz, channel: acceleration}   # a sign: sensor along -z
          hits: 1                # time data: number of impacts in the record
          force_window: true     # time data: force window (default true)
          exponential_tau: 0.1   # time data: exponential window [s] (default none)

    It says which model DOF each measured signal is: a file's own labels (a UFF's node and
    direction, the default (1, uz) of a time record) are replaced by it, the sign folded into
    H. ``channel`` names the time record's channels (required for .lvm input, ignored for FRF
    files). Every problem is reported together, located (ModelError)."""
    tree, loc, problems = _compose_file(path_or_text, text)
    if not isinstance(tree, dict) or tree.get("measurement") is None:
        if problems:
            raise ModelError(problems)
        return None
    m, base = tree["measurement"], ("measurement",)
    if not isinstance(m, dict):
        problems.append(loc.problem(base, f"expected a mapping ({', '.join(MEASUREMENT_KEYS)}), "
                                          f"found {m!r}"))
        raise ModelError(problems)
    _check_keys(loc, base, m, MEASUREMENT_KEYS, ("input", "outputs"), "measurement", problems)
    inp = _channel(loc, base + ("input",), m["input"], problems) if "input" in m else None
    outs = m.get("outputs")
    outputs = []
    if outs is not None:
        if not isinstance(outs, list) or not outs:
            problems.append(loc.problem(base + ("outputs",), f"expected a non-empty list of "
                                        f"channels, found {outs!r}"))
        else:
            outputs = [_channel(loc, base + ("outputs", k), e, problems)
                       for k, e in enumerate(outs)]
            labels = [o.label for o in outputs if o is not None]
            for k, lab in enumerate(labels):
                if lab in labels[:k]:
                    problems.append(loc.problem(base + ("outputs", k), f"DOF {lab[0]}:{lab[1]} "
                                                "is given twice"))
    hits = m.get("hits")
    if hits is not None and (isinstance(hits, bool) or not isinstance(hits, int) or hits < 1):
        problems.append(loc.problem(base + ("hits",), f"expected a number of impacts ≥ 1, "
                                                      f"found {hits!r}"))
    fw = m.get("force_window", True)
    if not isinstance(fw, bool):
        problems.append(loc.problem(base + ("force_window",), f"expected true or false, found "
                                                              f"{fw!r}"))
    tau = m.get("exponential_tau")
    if tau is not None:
        tau = _num(loc, base + ("exponential_tau",), tau, problems, "a time constant [s] > 0")
        if tau is not INVALID and not (np.isfinite(tau) and tau > 0):
            problems.append(loc.problem(base + ("exponential_tau",), f"expected a time "
                                        f"constant [s] > 0, found {tau:g}"))
    if problems:
        raise ModelError(problems)
    l_ = loc.value(base)
    return MeasurementMap(inp, tuple(outputs), hits, fw, tau,
                          f"{l_.file}:{l_.line}:{l_.column}" if l_.line else l_.file)


def parameter(name: str, kind: str, select: dict, key: str | None = None, *,
              initial: float | None = None, bounds=(0.0, np.inf),
              scale: float | None = None) -> UpdateParameter:
    """An :class:`UpdateParameter` built in Python (checked like the file's entries)."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}; expected one of {', '.join(KINDS)}")
    default, allowed = KINDS[kind]
    key = key or default
    if key not in allowed:
        raise ValueError(f"kind {kind} takes key one of {', '.join(allowed)}, found {key!r}")
    bad = [k for k in select if k not in SELECT_KEYS]
    if bad or not select:
        raise ValueError(f"select: expected a mapping of {', '.join(SELECT_KEYS)}, found "
                         f"{select!r}")
    return UpdateParameter(name, kind, dict(select), key, initial, float(bounds[0]),
                           float(bounds[1]), scale)


__all__ = ["UpdateParameter", "ParameterSet", "read_parameters", "parameter", "KINDS",
           "MeasuredChannel", "MeasurementMap", "read_measurement"]
