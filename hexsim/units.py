"""The units hexsim's config tables are written in, converted with the arithmetic its readers
have always used (``v * 1e-3`` for mm, ``v * math.radians(1.0)`` for deg: not hexrun's
``v / 1000`` and ``math.radians(v)``, which differ from them in the last bit for some values)."""

from __future__ import annotations

import math

from hexrun.config.param import scaled, si_unit

MM = scaled("mm", "m", 1e-3)
DEG = scaled("deg", "rad", math.radians(1.0))
US = scaled("us", "s", 1e-6)
S, HZ, KG = si_unit("s"), si_unit("Hz"), si_unit("kg")
