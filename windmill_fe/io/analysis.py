"""The windmilling keys of a model's ``analysis:`` section (the job of ``windmill run``,
docs/windmilling-job.md): their schema, merged into :data:`windmill_fe.io.schema.ANALYSIS_FIELDS`
so that they are validated like any key (units, signs, unknown keys with a suggestion, located
``file:line:column``), and :func:`check_windmilling`, the checks one key cannot make alone
(ranges increasing, stage names, output names as text).

    analysis:
      windmill_speeds: [900 rpm, 1100 rpm]   # HBM continuation range
      campbell_speeds: [0, 1500 rpm]         # Campbell / unbalance range
      campbell_points: 20
      harmonics: 1                           # k = 0..H (of the fundamental Ω/ν)
      subharmonic: 1                         # ν: period 2πν/Ω (2: ½-EO terms)
      march_speeds: [1000 rpm]               # time-marching checks besides the automatic ones
      march_revolutions: 12
      march_steps_per_rev: 256               # time steps a revolution of those checks
      stability: hill                        # hill | reduced_monodromy | none
      skip: [renders]                        # stages left out
      outputs: [fan]                         # outputs reported (default: all)

A value given in the YAML is stored SI in ``Model.analysis`` (rad/s); what is absent is
derived from the model by the job (windmill_fe.jobs.windmilling.WindmillingSettings).
"""
from __future__ import annotations

from windmill_fe.element import Field
from windmill_fe.io.units import describe
from windmill_fe.io.wording import did_you_mean

__all__ = ["WINDMILLING_FIELDS", "WINDMILLING_LISTS", "WINDMILLING_STAGES", "STABILITY_METHODS",
           "check_windmilling", "is_windmilling_section"]

#: the stages of the windmilling job that ``skip:`` may name
WINDMILLING_STAGES = ("campbell", "unbalance", "hbm", "stability", "time_marching", "renders")
#: ``stability:`` methods (hill: Hill's method on a Craig–Bampton basis; reduced_monodromy:
#: Floquet multipliers of the Craig–Bampton-reduced monodromy matrix; none: no stability)
STABILITY_METHODS = ("hill", "reduced_monodromy", "none")

WINDMILLING_FIELDS = {
    "windmill_speeds": Field("floats", unit="speed", check="nonnegative", length=2,
                             doc="[low, high] speed range of the HBM continuation [rad/s]"),
    "campbell_speeds": Field("floats", unit="speed", check="nonnegative", length=2,
                             doc="[low, high] speed range of Campbell and unbalance [rad/s]"),
    "campbell_points": Field("int", check="positive", doc="speeds of the Campbell diagram"),
    "harmonics": Field("int", check="positive", doc="HBM harmonics k = 0..H of Ω/ν"),
    "subharmonic": Field("int", check="positive", doc="sub-harmonic index ν ≥ 1 (period "
                         "2πν/Ω; 2 adds the ½-EO terms)"),
    "march_speeds": Field("floats", unit="speed", check="positive",
                          doc="extra speeds of the time-marching checks [rad/s]"),
    "march_revolutions": Field("int", check="positive", doc="revolutions marched per check"),
    "march_steps_per_rev": Field("int", check="positive", doc="generalized-α steps per "
                                 "revolution of the time-marching checks (default 256)"),
    "stability": Field("choice", choices=STABILITY_METHODS, doc="stability method of the "
                       "branch points"),
    "max_points": Field("int", check="positive", doc="largest number of branch points"),
}
#: list-of-names keys, checked by :func:`check_windmilling`
WINDMILLING_LISTS = ("skip", "outputs")


def is_windmilling_section(analysis: dict) -> bool:
    """True if a model's (converted) ``analysis`` holds any windmilling key."""
    return any(k in analysis for k in (*WINDMILLING_FIELDS, *WINDMILLING_LISTS))


def check_windmilling(reader, path: tuple, value: dict, conv: dict) -> dict:
    """The cross-key checks of the windmilling keys of ``analysis:`` (``value`` the YAML
    mapping, ``conv`` its converted keys), reported through ``reader.error`` at their place;
    returns the names lists {skip, outputs} that are valid."""
    for key in ("windmill_speeds", "campbell_speeds"):
        v = conv.get(key)
        if isinstance(v, list) and len(v) == 2 and not v[0] < v[1]:
            reader.error(path + (key,), f"{key} must be an increasing range [low, high], "
                                        f"found [{v[0]:g}, {v[1]:g}] rad/s")
    if conv.get("windmill_speeds") and conv["windmill_speeds"][0] <= 0:
        reader.error(path + ("windmill_speeds", 0), "the HBM continuation needs a speed > 0 "
                                                    "(the period 2πν/Ω)")
    out = {}
    for key in WINDMILLING_LISTS:
        if key not in value or value[key] is None:
            continue
        items = value[key]
        if not isinstance(items, list):
            reader.error(path + (key,), f"expected a list of names, found {describe(items)}")
            continue
        names = []
        for i, name in enumerate(items):
            if not isinstance(name, str):
                reader.error(path + (key, i), f"expected a name, found {describe(name)}")
            elif key == "skip" and name not in WINDMILLING_STAGES:
                reader.error(path + (key, i), f"unknown stage {name!r}"
                             f"{did_you_mean(name, WINDMILLING_STAGES)}; stages: "
                             f"{', '.join(WINDMILLING_STAGES)}")
            else:
                names.append(name)
        out[key] = names
    return out
