"""Design configuration: a TOML file (or the built-in benchmark) -> validated frozen dataclasses.

Every table and key is checked: an unknown key, a missing key or a value of the wrong kind raises
:class:`ConfigError` naming the key (``plate.h``, ``patches[2].x``...) and what is expected.
See ``examples/benchmark.toml`` for the full schema; SI units throughout.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from .circuits.oneport import check_name
from shuntcircuit.mechanics.plate import PatchGeometry, Plate


class ConfigError(ValueError):
    """A configuration file is malformed; the message names the key."""


@dataclass(frozen=True)
class Band:
    """Frequency band (Hz): analysis grid ``f_min..f_max`` with ``points`` log-spaced points; fits start at
    ``fit_from`` ("mof2" = the frequency where MOF = 2, or a number in Hz)."""

    f_min: float = 50.0
    f_max: float = 3000.0
    points: int = 400
    fit_from: str | float = "mof2"


@dataclass(frozen=True)
class FitOptions:
    target: str = "infinite"
    cn_margin: float = 0.02
    signs: str = "free"


@dataclass(frozen=True)
class OpampOptions:
    model: str = "ideal"
    A0: float = 1e5
    GBW: float = 1e6


@dataclass(frozen=True)
class StabilityOptions:
    """What a recommended design must survive: relative drift of the blocked capacitance ``drift`` (the
    temperature drift, e.g. 0.05 = +/-5 %), the op-amps' gain-bandwidth spread ``gbw_spread`` (a factor
    either way about ``opamp.GBW``) and ``margin``, the extra drift every as-built check must cover (room
    for what is not modelled, e.g. component tolerances: about 1.2 times the tolerance of the negative
    capacitors and NIC resistors)."""

    drift: float = 0.05
    gbw_spread: float = 2.0
    margin: float = 0.002


@dataclass(frozen=True)
class EnsembleOptions:
    n: int = 50
    seed: int = 0
    randomisation: str = "perturbation"


@dataclass(frozen=True)
class PatchSpec:
    name: str
    geometry: PatchGeometry
    thickness: float


@dataclass(frozen=True)
class DesignConfig:
    """Everything ``shuntcircuit design`` needs. Build with :func:`load_config` or :func:`benchmark_config`."""

    name: str
    plate: Plate
    material: object  # shuntcircuit.piezo.PiezoMaterial
    patches: tuple[PatchSpec, ...]
    band: Band
    fit: FitOptions
    opamp: OpampOptions
    ensemble: EnsembleOptions
    source: str = "<built-in benchmark>"
    stability: StabilityOptions = StabilityOptions()

    def piezo_patches(self):
        """The patches as :class:`shuntcircuit.piezo.Patch` objects, in config order."""
        from shuntcircuit.transducer.piezo import Patch

        return [Patch(geometry=p.geometry, material=self.material, thickness=p.thickness) for p in self.patches]


_TABLES = {"design", "plate", "material", "patch_defaults", "patches", "band", "fit", "opamp", "ensemble",
           "stability"}


def benchmark_path() -> Path:
    """Path of the built-in benchmark TOML (the same text as ``examples/benchmark.toml``)."""
    return Path(str(resources.files("shuntcircuit") / "data" / "benchmark.toml"))


def benchmark_config() -> DesignConfig:
    """The built-in benchmark: 1.2 x 1.0 x 0.0015 m aluminium plate, six 50 mm PZT-5A patches (Fig. 10)."""
    return load_config(benchmark_path(), _source="<built-in benchmark>")


def load_config(path, _source: str | None = None) -> DesignConfig:
    """Read and validate a design TOML file. Raises :class:`ConfigError` naming the offending key."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"config file not found: {path}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    return config_from_dict(data, source=_source or str(path))


def config_from_dict(data: dict, source: str = "<dict>") -> DesignConfig:
    """Validate a parsed TOML mapping (see :func:`load_config`)."""
    _no_unknown(data, _TABLES, "")
    design = _table(data, "design", required=False)
    _no_unknown(design, {"name"}, "design.")
    name = design.get("name", "design")
    try:
        check_name(name, "design.name")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None

    plate_t = _table(data, "plate")
    keys = ("Lx", "Ly", "h", "E", "nu", "rho", "eta")
    _no_unknown(plate_t, set(keys), "plate.")
    plate_kw = {k: _number(plate_t, k, "plate.") for k in keys}
    plate = _build("plate", Plate, plate_kw)

    material = _material(_table(data, "material", required=False))

    defaults = _table(data, "patch_defaults", required=False)
    _no_unknown(defaults, {"a", "b", "thickness"}, "patch_defaults.")
    plist = data.get("patches")
    if not isinstance(plist, list) or not plist:
        raise ConfigError("patches: expected at least one [[patches]] table with name, x, y (and a, thickness)")
    patches = []
    for i, p in enumerate(plist):
        where = f"patches[{i}]."
        if not isinstance(p, dict):
            raise ConfigError(f"patches[{i}]: expected a table, got {type(p).__name__}")
        _no_unknown(p, {"name", "x", "y", "a", "b", "thickness"}, where)
        pname = p.get("name", f"P{i + 1}")
        try:
            check_name(pname, f"{where}name")
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        merged = {**defaults, **p}
        a = _number(merged, "a", where)
        b = _number(merged, "b", where) if "b" in merged else None
        geom = _build(where.rstrip("."), PatchGeometry, {"x": _number(p, "x", where), "y": _number(p, "y", where),
                                                         "a": a, "b": b})
        try:
            geom.check_inside(plate, name=f"{where}(x, y, a, b)")
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        thickness = _number(merged, "thickness", where)
        if not thickness > 0:
            raise ConfigError(f"{where}thickness must be > 0 m; got {thickness!r}")
        patches.append(PatchSpec(pname, geom, thickness))
    names = [p.name for p in patches]
    if len(set(names)) != len(names):
        raise ConfigError(f"patches: names must be unique; got {names}")
    for i in range(len(patches)):
        for j in range(i + 1, len(patches)):
            if patches[i].geometry.overlaps(patches[j].geometry):
                raise ConfigError(f"patches[{i}] ({patches[i].name}) and patches[{j}] ({patches[j].name}) overlap")

    band_t = _options_table(data, "band", Band)
    band = Band(
        f_min=_number(band_t, "f_min", "band.", Band.f_min),
        f_max=_number(band_t, "f_max", "band.", Band.f_max),
        points=_integer(band_t, "points", "band.", Band.points),
        fit_from=band_t.get("fit_from", Band.fit_from),
    )
    if not 0 < band.f_min < band.f_max:
        raise ConfigError(f"band: need 0 < f_min < f_max (Hz); got f_min={band.f_min}, f_max={band.f_max}")
    if band.points < 10:
        raise ConfigError(f"band.points must be >= 10; got {band.points}")
    if isinstance(band.fit_from, str):
        if band.fit_from != "mof2":
            raise ConfigError(f"band.fit_from must be \"mof2\" or a frequency in Hz; got {band.fit_from!r}")
    elif isinstance(band.fit_from, bool) or not isinstance(band.fit_from, int | float):
        raise ConfigError(f"band.fit_from must be \"mof2\" or a frequency in Hz; got {band.fit_from!r}")
    elif not band.f_min <= band.fit_from < band.f_max:
        raise ConfigError(f"band.fit_from must lie in [f_min, f_max) = [{band.f_min}, {band.f_max}) Hz; "
                          f"got {band.fit_from}")

    fit_t = _options_table(data, "fit", FitOptions)
    fit = FitOptions(
        target=_choice(fit_t, "target", "fit.", ("infinite", "ensemble"), FitOptions.target),
        cn_margin=_number(fit_t, "cn_margin", "fit.", FitOptions.cn_margin),
        signs=_choice(fit_t, "signs", "fit.", ("free", "paper"), FitOptions.signs),
    )
    if not 0 <= fit.cn_margin < 1:
        raise ConfigError(f"fit.cn_margin must lie in [0, 1); got {fit.cn_margin}")

    op_t = _options_table(data, "opamp", OpampOptions)
    opamp = OpampOptions(
        model=_choice(op_t, "model", "opamp.", ("ideal", "single-pole"), OpampOptions.model),
        A0=_number(op_t, "A0", "opamp.", OpampOptions.A0),
        GBW=_number(op_t, "GBW", "opamp.", OpampOptions.GBW),
    )
    if not (opamp.A0 > 1 and opamp.GBW > 0):
        raise ConfigError(f"opamp: need A0 > 1 and GBW > 0 Hz; got A0={opamp.A0}, GBW={opamp.GBW}")

    ens_t = _options_table(data, "ensemble", EnsembleOptions)
    ens = EnsembleOptions(
        n=_integer(ens_t, "n", "ensemble.", EnsembleOptions.n),
        seed=_integer(ens_t, "seed", "ensemble.", EnsembleOptions.seed),
        randomisation=_choice(ens_t, "randomisation", "ensemble.", ("perturbation", "masses"),
                              EnsembleOptions.randomisation),
    )
    if ens.n < 1:
        raise ConfigError(f"ensemble.n must be >= 1; got {ens.n}")

    st_t = _options_table(data, "stability", StabilityOptions)
    stab = StabilityOptions(
        drift=_number(st_t, "drift", "stability.", StabilityOptions.drift),
        gbw_spread=_number(st_t, "gbw_spread", "stability.", StabilityOptions.gbw_spread),
        margin=_number(st_t, "margin", "stability.", StabilityOptions.margin),
    )
    if not 0 <= stab.drift < 0.5:
        raise ConfigError(f"stability.drift must lie in [0, 0.5) (relative Cp drift); got {stab.drift}")
    if not 0 <= stab.margin < 0.1:
        raise ConfigError(f"stability.margin must lie in [0, 0.1) (relative Cp drift); got {stab.margin}")
    if not 1 <= stab.gbw_spread <= 100:
        raise ConfigError(f"stability.gbw_spread must lie in [1, 100] (factor either way); got {stab.gbw_spread}")

    return DesignConfig(name, plate, material, tuple(patches), band, fit, opamp, ens, source, stab)


# ---------------------------------------------------------------------------------------------------------
def _material(t: dict):
    from shuntcircuit.transducer import piezo

    presets = {"PZT5A": piezo.PZT5A}
    preset = t.get("preset", "PZT5A")
    if preset not in presets:
        raise ConfigError(f"material.preset must be one of {sorted(presets)}; got {preset!r}")
    base = presets[preset]
    fields = {f.name for f in dataclasses.fields(base)}
    overrides = {k: v for k, v in t.items() if k != "preset"}
    unknown = set(overrides) - fields
    if unknown:
        valid = ", ".join(sorted(fields))
        raise ConfigError(f"material: unknown key(s) {sorted(unknown)}; valid keys: preset, {valid}")
    if not overrides:
        return base
    for k, v in overrides.items():
        if not isinstance(v, str) and (isinstance(v, bool) or not isinstance(v, int | float)):
            raise ConfigError(f"material.{k} must be a number; got {v!r}")
    try:
        return dataclasses.replace(base, **overrides)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"material: {exc}") from None


def _options_table(data: dict, key: str, cls) -> dict:
    """The optional table ``[key]``, checked to hold only the fields of the dataclass ``cls``."""
    t = _table(data, key, required=False)
    _no_unknown(t, {f.name for f in dataclasses.fields(cls)}, f"{key}.")
    return t


def _table(data: dict, key: str, required: bool = True) -> dict:
    if key not in data:
        if required:
            raise ConfigError(f"missing table [{key}]")
        return {}
    t = data[key]
    if not isinstance(t, dict):
        raise ConfigError(f"{key}: expected a table, got {type(t).__name__}")
    return t


def _no_unknown(t: dict, allowed: set, prefix: str) -> None:
    unknown = set(t) - set(allowed)
    if unknown:
        raise ConfigError(f"unknown key(s) {sorted(prefix + k for k in unknown)}; valid: "
                          f"{', '.join(sorted(prefix + k for k in allowed))}")


def _number(t: dict, key: str, prefix: str, default=None) -> float:
    if key not in t:
        if default is None:
            raise ConfigError(f"missing key {prefix}{key} (a number, SI units)")
        return default
    v = t[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ConfigError(f"{prefix}{key} must be a finite number (SI units); got {v!r}")
    return float(v)


def _integer(t: dict, key: str, prefix: str, default: int) -> int:
    v = t.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int):
        raise ConfigError(f"{prefix}{key} must be an integer; got {v!r}")
    return v


def _choice(t: dict, key: str, prefix: str, choices, default: str) -> str:
    v = t.get(key, default)
    if v not in choices:
        raise ConfigError(f"{prefix}{key} must be one of {list(choices)}; got {v!r}")
    return v


def _build(where: str, cls, kwargs):
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{where}: {exc}") from None
