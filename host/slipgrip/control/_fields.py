"""Range rules of the controller configs (checked here: the C steps of slip.h take them as given): each field
carries its rule in its metadata beside the "allowed" text the core_c wrappers' config fields give (read with
slipgrip.core._ffi.allowed), so the check and its message are one, and `validate` names every field out of
range with its value and the allowed range. `c_config` and `c_contact` hand the checked values to slip.h."""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

from slipgrip.core._ffi import allowed


def ranged(default: float, text: str, ok: Callable[[float], bool]) -> Any:
    """A dataclass field defaulting to `default` whose value must be finite and satisfy `ok`; `text` is the
    allowed range in words, with its SI unit."""
    return dataclasses.field(default=default, metadata={"allowed": text, "ok": ok})


def positive(default: float, unit: str) -> Any:
    """A field that must be finite and > 0 (`unit`: its SI unit)."""
    return ranged(default, f"finite, > 0 ({unit})", lambda v: v > 0)


def nonnegative(default: float, unit: str) -> Any:
    """A field that must be finite and ≥ 0 (`unit`: its SI unit)."""
    return ranged(default, f"finite, ≥ 0 ({unit})", lambda v: v >= 0)


def decay_factor(default: float) -> Any:
    """A per-step exponential decay factor: finite, in [0, 1) (0 follows at once; 1 or more never decays or
    diverges)."""
    return ranged(default, "finite, 0 ≤ value < 1 (per step; 0: at once)", lambda v: 0 <= v < 1)


def validate(cfg: Any) -> None:
    """Raises ValueError naming each field of the dataclass `cfg` outside its range (its value and the
    allowed range); fields without a rule are not checked."""
    bad = []
    for f in dataclasses.fields(cfg):
        ok = f.metadata.get("ok")
        if ok is None:
            continue
        value = getattr(cfg, f.name)
        try:
            good = math.isfinite(value) and bool(ok(value))
        except TypeError:
            good = False
        if not good:
            bad.append(f"{f.name} = {value!r} (allowed: {allowed(type(cfg), f.name)})")
    if bad:
        raise ValueError(f"{type(cfg).__name__}: " + "; ".join(bad))


def c_config(cfg: Any, ctype: str):
    """The C struct `ctype` (slip.h) holding the dataclass `cfg`'s fields, by name."""
    from slipgrip._core import ffi

    def c_value(v: Any) -> Any:
        return int(v) if isinstance(v, bool) else float(v)

    return ffi.new(f"{ctype} *", {f.name: c_value(getattr(cfg, f.name)) for f in dataclasses.fields(cfg)})


def c_contact(contact: Any) -> tuple[float, float]:
    """A ContactEstimate (μ̄_c, r̄ in m) as the C steps take an sg_contact_t by value."""
    return float(contact.mu_c), float(contact.r)
