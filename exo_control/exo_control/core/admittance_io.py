"""YAML files of the admittance-shaping design (pure Python, no rclpy).

- model file (input of ``admittance_synthesize``): ``model:`` the eight parameters of :class:`LegExoParams`
  (missing ones take the paper's values), optional ``design:`` overrides of :class:`DesignSettings`;
- gains file (output): ``admittance_gains:`` {K_theta, K_omega, K_alpha, omega_l0} plus every margin, the model
  and the settings it was made for, so the file documents itself. The node loads it with :func:`load_gains`.
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import asdict, fields
from pathlib import Path

import yaml

from .admittance_design import DesignSettings, SynthesisResult
from .admittance_model import AdmittanceGains, LegExoParams


class DesignFileError(ValueError):
    """A model or gains file that cannot be used (missing, malformed, bad values)."""


def _read(path: str | Path) -> dict:
    p = Path(path)
    if not p.is_file():
        raise DesignFileError(f"{p}: no such file")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise DesignFileError(f"{p}: not valid YAML ({exc})") from exc
    if not isinstance(data, dict):
        raise DesignFileError(f"{p}: expected a mapping at the top level")
    return data


def settings_from_dict(d: dict | None, base: DesignSettings | None = None) -> DesignSettings:
    base = base or DesignSettings()
    if not d:
        return base
    known = {f.name for f in fields(DesignSettings)}
    unknown = set(d) - known
    if unknown:
        raise DesignFileError(f"unknown design setting(s): {', '.join(sorted(unknown))} "
                              f"(known: {', '.join(sorted(known))})")
    kw = asdict(base)
    for k, v in d.items():
        if k == "epsilon" and (v is None or str(v).lower() in ("none", "null", "off")):
            kw[k] = None
        elif k in ("omega_l0_bounds", "x0") and v is not None:
            kw[k] = tuple(float(x) for x in v)
        elif k in ("n_freq", "maxfev"):
            kw[k] = int(v)
        elif k in ("passivity", "restarts"):
            kw[k] = bool(v)
        else:
            kw[k] = float(v)
    try:
        return DesignSettings(**kw)
    except (TypeError, ValueError) as exc:
        raise DesignFileError(f"design settings: {exc}") from exc


def load_model(path: str | Path) -> tuple[LegExoParams, DesignSettings]:
    """Read a model file: ``model:`` (LegExoParams fields) and optional ``design:`` (DesignSettings fields)."""
    data = _read(path)
    model = data.get("model")
    if not isinstance(model, dict):
        raise DesignFileError(f"{path}: needs a 'model:' mapping with I_h, b_h, k_h, I_e, b_e, k_e, b_c, k_c")
    merged = LegExoParams.paper().as_dict()
    merged.update(model)
    try:
        params = LegExoParams.from_dict(merged)
    except (TypeError, ValueError) as exc:
        raise DesignFileError(f"{path}: {exc}") from exc
    return params, settings_from_dict(data.get("design"))


def _plain(x):
    if isinstance(x, float) and math.isinf(x):
        return ".inf"
    if isinstance(x, tuple):
        return [_plain(v) for v in x]
    return x


def write_gains(path: str | Path, result: SynthesisResult, params: LegExoParams, settings: DesignSettings,
                note: str = "") -> Path:
    """Write the design of ``result`` (gains + margins + model + settings) to a YAML file."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    rep = result.report
    doc = {
        "admittance_gains": rep.gains.as_dict(),
        "target_assistance_ratio": float(result.target),
        "feasible": bool(result.feasible),
        "margins": rep.as_dict(),
        "continuation": [{"A_d": float(s.target), "A": float(s.report.A), "R": float(s.report.R),
                          "accepted": bool(s.accepted), **s.report.gains.as_dict()} for s in result.steps],
        "model": params.as_dict(),
        "design_settings": {k: _plain(v) for k, v in asdict(settings).items()},
        "generated": f"admittance_synthesize, {_dt.datetime.now().isoformat(timespec='seconds')}",
    }
    header = ("# Admittance-shaping hip gains (Nagarajan et al. 2016, spec/admittance_shaping.md), written by\n"
              "# admittance_synthesize. Units: K_theta N m/rad, K_omega N m s/rad, K_alpha kg m^2, omega_l0 rad/s.\n")
    if note:
        header += "".join(f"# {line}\n" for line in note.splitlines())
    p.write_text(header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=118))
    return p


def load_gains(path: str | Path) -> AdmittanceGains:
    """The gains of a gains file (``admittance_gains:`` mapping); refuses files marked infeasible."""
    data = _read(path)
    g = data.get("admittance_gains")
    if not isinstance(g, dict):
        raise DesignFileError(f"{path}: needs an 'admittance_gains:' mapping")
    if data.get("feasible") is False:
        raise DesignFileError(f"{path}: this design is marked infeasible; synthesize a feasible one")
    try:
        return AdmittanceGains.from_dict(g)
    except (TypeError, ValueError) as exc:
        raise DesignFileError(f"{path}: {exc}") from exc
