"""Configuration: JSON-Schema validation with defaults, and the cross-key physical checks.

:func:`validate_config` is what the Snakefile runs at start-up, before any job is scheduled, so a
bad config fails with a message naming the key and nothing is written. The schema lives in
``workflow/schemas/config.schema.yaml``.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from jsonschema import Draft202012Validator, validators
from jsonschema.exceptions import best_match

from ..lgs.guide_star import launch_angles
from ..lgs.sodium_profile import check_profile, read_profile
from ..optics.aperture import config_keys as aperture_keys
from ..optics.aperture import from_config as aperture_from_config
from ..optics.deformable_mirror import DeformableMirror
from ..pyramid.diffractive import Pyramid

#: The schema when running from a source checkout.
DEFAULT_SCHEMA = Path(__file__).resolve().parents[3] / "workflow" / "schemas" / "config.schema.yaml"


class ConfigError(ValueError):
    """A configuration value is invalid; ``key`` is its dotted path."""

    def __init__(self, key: str, message: str) -> None:
        self.key, self.message = key, message
        super().__init__(f"config key '{key}': {message}")


def _with_defaults(validator_class: type) -> type:
    """A validator class that fills ``default`` values of properties before validating them."""
    validate_properties = validator_class.VALIDATORS["properties"]

    def set_defaults(validator, properties, instance, schema):  # noqa: ANN001, ANN202
        if isinstance(instance, dict):
            for name, subschema in properties.items():
                if isinstance(subschema, dict) and "default" in subschema:
                    instance.setdefault(name, copy.deepcopy(subschema["default"]))
        yield from validate_properties(validator, properties, instance, schema)

    return validators.extend(validator_class, {"properties": set_defaults})


_DefaultingValidator = _with_defaults(Draft202012Validator)


@functools.lru_cache(maxsize=4)
def _parsed_schema(path: str, mtime: float) -> dict:
    """The schema file parsed once per path and modification time (libyaml's loader when
    present: the schema is read for the configuration and again for every variant)."""
    with open(path) as fh:
        return yaml.load(fh, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


def load_schema(path: str | Path | None = None) -> dict:
    """Read the config schema (YAML); a fresh copy for each caller."""
    p = Path(path or DEFAULT_SCHEMA)
    return copy.deepcopy(_parsed_schema(str(p.resolve()), p.stat().st_mtime))


def _key(path: Iterable[Any]) -> str:
    return ".".join(str(p) for p in path) or "<root>"


def validate_config(config: Mapping, schema_path: str | Path | None = None) -> dict:
    """Validate a configuration, fill its defaults and run the physical consistency checks.

    Parameters
    ----------
    config : mapping
        The configuration (as read from YAML).
    schema_path : path, optional
        Schema file; defaults to the repository's ``workflow/schemas/config.schema.yaml``.

    Returns
    -------
    dict
        A validated deep copy with defaults filled in.

    Raises
    ------
    ConfigError
        On the first problem found, naming the key (dotted path).
    """
    cfg = copy.deepcopy(dict(config))
    schema = load_schema(schema_path)
    validator = _DefaultingValidator(schema)
    err = best_match(validator.iter_errors(cfg))  # filling defaults on the way
    if err is not None:
        path = list(err.absolute_path)
        if err.validator == "additionalProperties":
            extra = sorted(set(err.instance) - set(err.schema.get("properties", {})))
            path = path + [extra[0]] if extra else path
            raise ConfigError(_key(path), "unknown key (not in the schema)")
        if err.validator == "required":
            missing = err.message.split("'")[1] if "'" in err.message else "?"
            raise ConfigError(_key(path + [missing]), "required key is missing")
        raise ConfigError(_key(path), err.message)
    _read_profiles(cfg)
    check_consistency(cfg)
    return cfg


PROJECT_DIR = Path(__file__).resolve().parents[3]
"""The project directory (the repository), where relative file paths are also looked for."""


def _read_profiles(cfg: dict) -> None:
    """Replace every sodium profile of kind ``file`` by its table (kind ``tabulated``, with the
    file as ``source``), so that the config slices hold the data (a changed file reruns what
    reads it), and check every table (:func:`lgswfs.lgs.sodium_profile.check_profile`)."""
    owners = [("lgs", cfg.get("lgs", {}), "sodium_profile")]
    study = cfg.get("conclusions_study", {}).get("sodium_profiles", {})
    owners += [("conclusions_study.sodium_profiles", study, name) for name in study]
    for where, owner, name in owners:
        prof = owner.get(name)
        if prof is None:
            continue
        key = f"{where}.{name}"
        if prof["kind"] == "file":
            path = Path(prof["path"])
            if not path.is_absolute() and not path.exists() and (PROJECT_DIR / path).exists():
                path = PROJECT_DIR / path
            try:
                h, d = read_profile(path)
            except ValueError as err:
                raise ConfigError(f"{key}.path", str(err)) from None
            owner[name] = {
                "kind": "tabulated",
                "source": str(prof["path"]),
                "altitudes_km": [float(x) for x in h],
                "density": [float(x) for x in d],
                "n_altitudes": prof["n_altitudes"],
            }
        elif prof["kind"] == "tabulated":
            try:
                check_profile(prof["altitudes_km"], prof["density"])
            except ValueError as err:
                raise ConfigError(f"{key}.density", str(err)) from None


def _check_telescope_modes(cfg: Mapping) -> None:
    """Check that each telescope's ``n_modes`` fits its DM's valid actuators (piston excluded)."""
    telescopes = cfg["telescopes"]
    for name, tel in telescopes.items():
        key = f"telescopes.{name}"
        dm = DeformableMirror(
            tel["diameter_m"],
            tel["n_subapertures"],
            tel["mechanical_coupling"],
            tel["valid_actuator_margin"],
            aperture=aperture_from_config(tel),
        )
        if tel["n_modes"] > dm.n_valid - 1:
            raise ConfigError(
                f"{key}.n_modes",
                f"{tel['n_modes']} modes but the DM has only {dm.n_valid} valid actuators "
                f"(at most {dm.n_valid - 1} modes, piston excluded)",
            )


def _check_pupils(cfg: Mapping) -> None:
    """Check that each telescope's ``pupil`` makes a pupil that its ``diameter_m`` holds (a
    segmented one brings its own central obstruction)."""
    for name, tel in cfg["telescopes"].items():
        if "pupil" not in tel:
            continue
        key = f"telescopes.{name}"
        try:
            aperture = aperture_from_config(tel)
        except ValueError as err:
            raise ConfigError(f"{key}.pupil", str(err)) from None
        kind = tel["pupil"]["kind"]
        if kind != "circular" and tel["central_obstruction"] != 0:
            raise ConfigError(
                f"{key}.central_obstruction",
                f"the {kind} pupil has its own obstruction: leave central_obstruction at 0",
            )
        if aperture.diameter > tel["diameter_m"] * (1 + 1e-9):
            raise ConfigError(
                f"{key}.diameter_m",
                f"{tel['diameter_m']} m does not hold the {kind} pupil, whose mirrors reach a "
                f"diameter of {aperture.diameter:.4f} m",
            )


def _check_launchers(cfg: Mapping) -> None:
    """Check that on a telescope whose pupil is configured the LGS launchers (the configured
    one and, for LTAO, the asterism's) do not sit on its lit mirrors, where a launch telescope
    would block the light: outside the pupil, behind its obstruction or over a gap wider than
    1 % of the diameter."""
    launch = cfg.get("lgs", {}).get("launch", {})
    fraction = launch.get("radius_fraction", 1.0)
    first = launch.get("position_angle_deg", -90.0)
    angles = launch_angles(first, cfg.get("ltao", {}).get("n_lgs", 1))
    for name, tel in cfg["telescopes"].items():
        if "pupil" not in tel:
            continue
        aperture = aperture_from_config(tel)
        r = fraction * tel["diameter_m"] / 2
        probe = 0.005 * tel["diameter_m"] * np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
        for a in np.radians(angles):
            x, y = r * np.cos(a) + probe[:, 0], r * np.sin(a) + probe[:, 1]
            if aperture.transmits(x, y).all():
                raise ConfigError(
                    "lgs.launch.radius_fraction",
                    f"a launcher at {r:.2f} m, position angle {np.degrees(a):.0f}°, sits on the "
                    f"lit pupil of telescopes.{name} (a launch telescope there blocks its light): "
                    "put it outside the pupil (≥ 1) or behind the obstruction",
                )


def _check_sensor_telescopes(cfg: Mapping) -> None:
    """Check that every Shack-Hartmann and pyramid design names a configured telescope."""
    telescopes = cfg["telescopes"]
    for family in ("shack_hartmann", "pyramid"):
        for name, sensor in cfg.get(family, {}).items():
            key = f"{family}.{name}"
            if sensor["telescope"] not in telescopes:
                raise ConfigError(
                    f"{key}.telescope",
                    f"unknown telescope '{sensor['telescope']}' (configured: {sorted(telescopes)})",
                )


def _check_pyramid_sampling(cfg: Mapping) -> None:
    """Check that every pyramid design's pupil sampling and padding build a :class:`Pyramid`."""
    telescopes = cfg["telescopes"]
    for name, pw in cfg.get("pyramid", {}).items():
        tel = telescopes[pw["telescope"]]
        try:
            Pyramid(
                tel["diameter_m"],
                pw["n_subapertures"],
                cfg["wavelength_sensing_m"],
                pw["modulation_lambda_over_d"],
                pupil_samples=pw["pupil_samples"],
                padding=pw["padding"],
            )
        except ValueError as err:
            raise ConfigError(f"pyramid.{name}.pupil_samples", str(err)) from None


def _check_study_designs(cfg: Mapping) -> None:
    """Check that the sensor designs named by the studies (by role) are configured."""
    studies = cfg.get("studies", {})
    for study, family in (
        ("pwfs_source_size", "pyramid"),
        ("pwfs_source_size", "transfer_from"),
        ("open_loop", "shack_hartmann"),
        ("lgs_centroiding", "shack_hartmann"),
        ("harmoni", "shack_hartmann"),
        ("harmoni", "reference"),
        ("harmoni", "cropped"),
        ("harmoni", "pyramid"),
    ):
        name = studies.get(study, {}).get(family)
        kind = "pyramid" if family in ("transfer_from", "pyramid") else "shack_hartmann"
        if name is not None and name not in cfg.get(kind, {}):
            raise ConfigError(
                f"studies.{study}.{family}",
                f"unknown {kind} design '{name}' (configured: {sorted(cfg.get(kind, {}))})",
            )


def _check_pyramid_lgs_models(cfg: Mapping) -> None:
    """Check that ``local_corrected`` pyramids have a correction from another design's study."""
    size = cfg.get("studies", {}).get("pwfs_source_size", {})
    for name, pw in cfg.get("pyramid", {}).items():
        if pw["lgs_model"] != "local_corrected":
            continue
        if size.get("pyramid") is None or not size.get("include_lgs", True):
            raise ConfigError(
                f"pyramid.{name}.lgs_model",
                "local_corrected needs the correction measured by studies.pwfs_source_size "
                "(set its pyramid, with include_lgs), or choose local or diffractive",
            )
        if size["pyramid"] == name:
            raise ConfigError(
                f"pyramid.{name}.lgs_model",
                "the design of studies.pwfs_source_size measures the correction: it cannot use it",
            )


def _check_shack_hartmann_designs(cfg: Mapping) -> None:
    """Check each Shack-Hartmann design's modes, pixel scale, field of view and weighting."""
    telescopes = cfg["telescopes"]
    for name, sh in cfg.get("shack_hartmann", {}).items():
        key = f"shack_hartmann.{name}"
        tel = telescopes.get(sh["telescope"], {})
        if tel and sh.get("n_modes", 0) > tel["n_modes"]:
            raise ConfigError(
                f"{key}.n_modes",
                f"{sh['n_modes']} modes but telescope '{sh['telescope']}' has {tel['n_modes']}",
            )
        if tel:
            lod = (
                cfg["wavelength_sensing_m"]
                / (tel["diameter_m"] / sh["n_subapertures"])
                * 206264.806
            )
            if sh["pixel_scale_arcsec"] > 20 * lod:
                raise ConfigError(
                    f"{key}.pixel_scale_arcsec",
                    f"{sh['pixel_scale_arcsec']}″ is over 20 λ/d ({lod:.3g}″) of the subaperture: "
                    "the spot would fall in one pixel",
                )
        if sh["fov_arcsec"] < sh["pixel_scale_arcsec"]:
            raise ConfigError(
                f"{key}.fov_arcsec",
                f"field of view {sh['fov_arcsec']}″ is smaller than one pixel "
                f"({sh['pixel_scale_arcsec']}″)",
            )
        w = sh["weighting"]
        if w["kind"] == "image_gaussian" and "fwhm_arcsec" not in w:
            raise ConfigError(f"{key}.weighting.fwhm_arcsec", "required for kind 'image_gaussian'")
        if sh["centroiding"] == "cog" and w["kind"] != "none":
            raise ConfigError(
                f"{key}.weighting.kind", "CoG centroiding takes weighting kind 'none'"
            )


def _check_study_shack_hartmann(cfg: Mapping) -> None:
    """Check that the ``shack_hartmann`` design of every study is configured."""
    for study, sub in cfg.get("studies", {}).items():
        name = sub.get("shack_hartmann")
        if name is not None and name not in cfg.get("shack_hartmann", {}):
            raise ConfigError(
                f"studies.{study}.shack_hartmann",
                f"unknown Shack-Hartmann design '{name}' (configured: {sorted(cfg.get('shack_hartmann', {}))})",
            )


def _check_ltao_designs(cfg: Mapping) -> None:
    """Check that the LTAO stage's Shack-Hartmann and pyramid designs are configured."""
    for family in ("shack_hartmann", "pyramid"):
        name = cfg.get("ltao", {}).get(family)
        if name is not None and name not in cfg.get(family, {}):
            raise ConfigError(
                f"ltao.{family}",
                f"unknown {family} design '{name}' (configured: {sorted(cfg.get(family, {}))})",
            )


def _check_prediction_systems(cfg: Mapping) -> None:
    """Check that each prediction system names configured designs and a closed-loop system."""
    for name, system in cfg.get("predictions", {}).get("systems", {}).items():
        key = f"predictions.systems.{name}"
        for family in ("shack_hartmann", "pyramid"):
            if system[family] not in cfg.get(family, {}):
                raise ConfigError(f"{key}.{family}", f"unknown {family} design '{system[family]}'")
        if system["fit_alias_from"] not in cfg.get("closed_loop", {}).get("systems", {}):
            raise ConfigError(
                f"{key}.fit_alias_from", f"'{system['fit_alias_from']}' is not a closed_loop system"
            )
    for i, name in enumerate(cfg.get("predictions", {}).get("noise_model", {}).get("systems", [])):
        if name not in cfg["predictions"].get("systems", {}):
            raise ConfigError(
                f"predictions.noise_model.systems[{i}]", f"'{name}' is not a predictions system"
            )
    loops = cfg.get("predictions", {}).get("loops", {})
    for i, name in enumerate(loops.get("systems", [])):
        if name not in cfg["predictions"].get("systems", {}):
            raise ConfigError(
                f"predictions.loops.systems[{i}]", f"'{name}' is not a predictions system"
            )
    if loops.get("systems"):
        grid = _grid(*cfg["predictions"]["magnitude_range"])
        for case, runs in loops["cases"].items():
            for i, m in enumerate(runs["magnitudes"]):
                if not np.any(np.isclose(grid, m, rtol=0, atol=1e-9)):
                    raise ConfigError(
                        f"predictions.loops.cases.{case}.magnitudes[{i}]",
                        f"{m} is not on the curves' grid (predictions.magnitude_range)",
                    )


def _check_estimator_systems(cfg: Mapping) -> None:
    """Check that each estimators system's designs exist and form one sensor on one telescope."""
    for name, system in cfg.get("estimators", {}).get("systems", {}).items():
        key = f"estimators.systems.{name}"
        for role, family in (
            ("shack_hartmann", "shack_hartmann"),
            ("matched_filter", "shack_hartmann"),
            ("pyramid", "pyramid"),
        ):
            if system[role] not in cfg.get(family, {}):
                raise ConfigError(f"{key}.{role}", f"unknown {family} design '{system[role]}'")
        wcog, mf = (cfg["shack_hartmann"][system[r]] for r in ("shack_hartmann", "matched_filter"))
        if mf["centroiding"] != "matched_filter":
            raise ConfigError(
                f"{key}.matched_filter",
                f"design '{system['matched_filter']}' has centroiding {mf['centroiding']!r}, "
                "not matched_filter",
            )
        same = ("telescope", "n_subapertures", "pixel_scale_arcsec", "fov_arcsec", "pupil_samples")
        for k in (*same, "valid_subaperture_threshold"):
            if wcog[k] != mf[k]:
                raise ConfigError(
                    f"{key}.matched_filter",
                    f"design '{system['matched_filter']}' is not the sensor of "
                    f"'{system['shack_hartmann']}' ({k} {mf[k]} against {wcog[k]})",
                )
        if cfg["pyramid"][system["pyramid"]]["telescope"] != wcog["telescope"]:
            raise ConfigError(
                f"{key}.pyramid", "the SH and pyramid designs are on different telescopes"
            )
        if system["fit_alias_from"] not in cfg.get("closed_loop", {}).get("systems", {}):
            raise ConfigError(
                f"{key}.fit_alias_from", f"'{system['fit_alias_from']}' is not a closed_loop system"
            )
        loop = system.get("loop")
        if loop is not None:
            cl = cfg.get("closed_loop", {}).get("systems", {}).get(loop["closed_loop"])
            if cl is None:
                raise ConfigError(
                    f"{key}.loop.closed_loop",
                    f"'{loop['closed_loop']}' is not a closed_loop system",
                )
            if cfg["shack_hartmann"][cl["shack_hartmann"]]["telescope"] != wcog["telescope"]:
                raise ConfigError(
                    f"{key}.loop.closed_loop",
                    f"'{loop['closed_loop']}' is not on the telescope {wcog['telescope']}",
                )


def _check_estimator_noise_models(cfg: Mapping) -> None:
    """Check that ``estimators.noise_model.systems`` names estimators systems."""
    e = cfg.get("estimators", {})
    for i, name in enumerate(e.get("noise_model", {}).get("systems", [])):
        if name not in e.get("systems", {}):
            raise ConfigError(
                f"estimators.noise_model.systems[{i}]", f"'{name}' is not an estimators system"
            )


def _check_ltao_pyramid_estimator(cfg: Mapping) -> None:
    """Check that the LTAO stage's pyramid design uses the least-squares estimator."""
    lt = cfg.get("ltao", {})
    pw_lt = cfg.get("pyramid", {}).get(lt.get("pyramid"), {})
    if pw_lt.get("estimator", "least_squares") != "least_squares":
        raise ConfigError(
            "ltao.pyramid",
            f"design '{lt['pyramid']}' has estimator {pw_lt['estimator']!r}: the LTAO stage "
            "combines least-squares pyramids (the weighted LTAO pyramid is in results/estimators)",
        )


def _check_ltao_prediction(cfg: Mapping) -> None:
    """Check that the LTAO stage's ``prediction``, if set, is a configured predictions system
    with the LTAO's designs: its single sensors are the LTAO systems' one-LGS case."""
    lt = cfg.get("ltao", {})
    if "prediction" not in lt:
        return
    system = cfg.get("predictions", {}).get("systems", {}).get(lt["prediction"])
    if system is None:
        raise ConfigError("ltao.prediction", f"'{lt['prediction']}' is not a predictions system")
    for family in ("shack_hartmann", "pyramid"):
        if family in lt and system.get(family) != lt[family]:
            raise ConfigError(
                f"ltao.{family}",
                f"'{lt[family]}' is not the {family} design of ltao.prediction "
                f"'{lt['prediction']}' ('{system.get(family)}'): the LTAO systems combine the "
                "prediction's single sensors",
            )


def _check_closed_loop_systems(cfg: Mapping) -> None:
    """Check each closed-loop system's designs, their telescope and the science sampling."""
    cl = cfg.get("closed_loop", {})
    for name, system in cl.get("systems", {}).items():
        key = f"closed_loop.systems.{name}"
        sensors = {}
        for family in ("shack_hartmann", "pyramid"):
            design = system[family]
            if design not in cfg.get(family, {}):
                raise ConfigError(
                    f"{key}.{family}",
                    f"unknown {family} design '{design}' (configured: {sorted(cfg.get(family, {}))})",
                )
            sensors[family] = cfg[family][design]
        if sensors["shack_hartmann"]["telescope"] != sensors["pyramid"]["telescope"]:
            raise ConfigError(
                f"{key}.pyramid", "the SH and pyramid designs are on different telescopes"
            )
        for family, sensor in sensors.items():
            p = sensor["pupil_samples"]
            if cl["science_samples"] % p:
                raise ConfigError(
                    "closed_loop.science_samples",
                    f"{cl['science_samples']} is not a multiple of {family}.{system[family]}.pupil_samples ({p})",
                )


def _check_loop_noise_systems(cfg: Mapping) -> None:
    """Check that the loop-noise study names configured closed-loop systems."""
    study = cfg.get("studies", {}).get("loop_noise", {})
    systems = cfg.get("closed_loop", {}).get("systems", {})
    for name in study.get("systems", {}):
        if name not in systems:
            raise ConfigError(
                f"studies.loop_noise.systems.{name}",
                f"not a closed-loop system (configured: {sorted(systems)})",
            )


def _check_sodium_profile(cfg: Mapping) -> None:
    """Check the altitude bounds, peak and multi-peak lengths of ``lgs.sodium_profile``."""
    lgs = cfg.get("lgs")
    if lgs:
        prof = lgs["sodium_profile"]
        key = "lgs.sodium_profile"
        if "bottom_km" in prof and prof["top_km"] <= prof["bottom_km"]:
            raise ConfigError(f"{key}.top_km", "must be above bottom_km")
        if prof["kind"] == "top_hat_peak" and not (
            prof["bottom_km"] <= prof["peak_altitude_km"] <= prof["top_km"]
        ):
            raise ConfigError(f"{key}.peak_altitude_km", "must lie between bottom_km and top_km")
        if prof["kind"] == "multi_peak" and not (
            len(prof["altitudes_km"]) == len(prof["fwhms_km"]) == len(prof["weights"])
        ):
            raise ConfigError(
                f"{key}.weights", "altitudes_km, fwhms_km and weights differ in length"
            )


def check_consistency(cfg: Mapping) -> None:
    """Cross-key physical checks that JSON Schema cannot express.

    Raises
    ------
    ConfigError
        Naming the offending key.
    """
    _check_pupils(cfg)
    _check_launchers(cfg)
    _check_telescope_modes(cfg)
    _check_sensor_telescopes(cfg)
    _check_pyramid_sampling(cfg)
    _check_study_designs(cfg)
    _check_pyramid_lgs_models(cfg)
    _check_shack_hartmann_designs(cfg)
    _check_study_shack_hartmann(cfg)
    _check_ltao_designs(cfg)
    _check_prediction_systems(cfg)
    _check_estimator_systems(cfg)
    _check_estimator_noise_models(cfg)
    _check_ltao_pyramid_estimator(cfg)
    _check_ltao_prediction(cfg)
    _check_closed_loop_systems(cfg)
    _check_loop_noise_systems(cfg)
    _check_sodium_profile(cfg)


def with_override(cfg: Mapping, override: Mapping) -> dict:
    """A deep copy of ``cfg`` with a variant's ``override`` merged into it.

    Mappings are merged key by key, other values replaced. A mapping of the override that has a
    ``kind`` (a sodium profile, a weighting) replaces the whole mapping it overrides when its kind
    differs, since the keys it may hold depend on the kind.
    """
    out = copy.deepcopy(dict(cfg))
    for key, value in override.items():
        base = out.get(key)
        if (
            isinstance(value, Mapping)
            and isinstance(base, Mapping)
            and value.get("kind", base.get("kind")) == base.get("kind")
        ):
            out[key] = with_override(base, value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def variant_overrides(cfg: Mapping) -> dict[str, dict]:
    """Variant name → its override of the configuration.

    The ``conclusions_study`` section names its variants ``na_<profile>`` (``lgs.sodium_profile``
    replaced), ``na_peak_fraction<f>`` and ``na_peak_fwhm_km<w>`` (one parameter of the
    baseline's top_hat_peak changed; a value equal to the baseline's is skipped) and
    ``w<fwhm>`` (the FWHM of the LTAO SH design's weighting Gaussian, e.g. ``w0.25``); the
    ``variants`` section adds any named override.

    Raises
    ------
    ConfigError
        A weighting width for a weighting without a Gaussian, or a ``variants`` name that the
        conclusions study already uses.
    """
    study = cfg.get("conclusions_study", {})
    out: dict[str, dict] = {}
    for name, profile in study.get("sodium_profiles", {}).items():
        out[f"na_{name}"] = {"lgs": {"sodium_profile": dict(profile)}}
    for key, values in (("peak_fraction", "peak_fractions"), ("peak_fwhm_km", "peak_fwhms_km")):
        if not study.get(values):
            continue
        kind = cfg["lgs"]["sodium_profile"]["kind"]
        if kind != "top_hat_peak":
            raise ConfigError(
                f"conclusions_study.{values}",
                f"lgs.sodium_profile is '{kind}'; its peak can only be varied for top_hat_peak",
            )
        for v in study[values]:
            if float(v) != cfg["lgs"]["sodium_profile"][key]:  # the baseline is already there
                out[f"na_{key}{float(v):g}"] = {"lgs": {"sodium_profile": {key: float(v)}}}
    widths = study.get("weighting_fwhm_arcsec", [])
    if widths:
        design = cfg["ltao"]["shack_hartmann"]
        kind = cfg["shack_hartmann"][design]["weighting"].get("kind")
        if kind != "image_gaussian":
            raise ConfigError(
                "conclusions_study.weighting_fwhm_arcsec",
                f"shack_hartmann.{design}.weighting is '{kind}'; "
                "a width can only be varied for kind image_gaussian",
            )
        for w in widths:
            out[f"w{float(w):g}"] = {
                "shack_hartmann": {design: {"weighting": {"fwhm_arcsec": float(w)}}}
            }
    for name, override in cfg.get("variants", {}).items():
        if name in out:
            raise ConfigError(f"variants.{name}", "the conclusions study already has this name")
        out[name] = dict(override)
    return out


VARIANT_FIXED = ("telescopes", "shack_hartmann", "pyramid")
"""Sections whose keys (the telescopes and designs) a variant may not add or remove (the rules'
wildcards are the baseline's; the closed-loop systems are guarded by :func:`fit_alias_slice`)."""


def variant_configs(cfg: Mapping, schema_path: str | Path | None = None) -> dict[str, dict]:
    """Variant name → the validated configuration of that variant.

    Raises
    ------
    ConfigError
        Naming ``variants.<name>.<key>`` when the changed configuration is invalid, or when the
        variant adds or removes a telescope or a design, or changes what the baseline's
        fit + alias loops depend on (the atmosphere, the closed-loop section).
    """
    out = {}
    for name, override in variant_overrides(cfg).items():
        merged = with_override({k: v for k, v in cfg.items() if k != "variants"}, override)
        try:
            vcfg = validate_config(merged, schema_path)
        except ConfigError as err:
            raise ConfigError(f"variants.{name}.{err.key}", err.message) from None
        for section in VARIANT_FIXED:
            if set(vcfg[section]) != set(cfg[section]):
                raise ConfigError(
                    f"variants.{name}.{section}",
                    "a variant may change designs, not add or remove them",
                )
        for system in cfg["closed_loop"]["systems"]:
            if fit_alias_slice(vcfg, system) != fit_alias_slice(cfg, system):
                raise ConfigError(
                    f"variants.{name}",
                    f"it changes the fit + alias loops of closed_loop.systems.{system}, "
                    "which variants read from the baseline",
                )
        out[name] = vcfg
    return out


def lgs_model_slice(cfg: Mapping) -> dict:
    """The LGS section without its magnitudes (which change noise levels, not the sensor models)."""
    return {k: v for k, v in cfg["lgs"].items() if k != "magnitudes"}


def shack_hartmann_slice(cfg: Mapping, name: str) -> dict:
    """The config slice of the Shack-Hartmann stages of design ``name``: the design, its
    telescope, the LGS and the sensing wavelength (and for a matched filter the photometry and
    the detector's RON: its design flux)."""
    sh = cfg["shack_hartmann"][name]
    out = {
        "design": name,
        **sh,
        "telescope_config": {"name": sh["telescope"], **cfg["telescopes"][sh["telescope"]]},
        "lgs": lgs_model_slice(cfg),
        "wavelength_sensing_m": cfg["wavelength_sensing_m"],
    }
    if sh["centroiding"] == "matched_filter":  # its design flux
        out["photometry"] = cfg["photometry"]
        out["ron_electrons"] = cfg["detector"]["ron_electrons"]
    else:  # the matched filter's settings do not change a (W)CoG design's datasets
        out.pop("matched_filter", None)
    return out


def pyramid_slice(cfg: Mapping, name: str) -> dict:
    """The config slice of the pyramid stages of design ``name``."""
    pw = cfg["pyramid"][name]
    out = {
        "design": name,
        **pw,
        "telescope_config": {"name": pw["telescope"], **cfg["telescopes"][pw["telescope"]]},
        "lgs": lgs_model_slice(cfg),
        "wavelength_sensing_m": cfg["wavelength_sensing_m"],
    }
    if pw.get("estimator", "least_squares") == "weighted":  # its design flux
        out["photometry"] = cfg["photometry"]
        out["ron_electrons"] = cfg["detector"]["ron_electrons"]
    else:  # the least-squares designs' datasets do not depend on the weighting's settings
        out.pop("estimator", None)
        out.pop("weighted", None)
    return out


def least_squares_twin(cfg: Mapping, name: str) -> str | None:
    """The least-squares pyramid design whose optics are those of the weighted design ``name``
    (every key of its section but ``estimator`` and ``weighted`` equal), or None (also when
    ``name`` is not weighted). Its NGS interaction matrix is the weighted design's: the NGS
    stage of ``name`` reweights it instead of computing it again."""
    designs = cfg["pyramid"]

    def estimator(d: str) -> str:
        return designs[d].get("estimator", "least_squares")

    def optics(d: str) -> dict:
        return {k: v for k, v in designs[d].items() if k not in ("estimator", "weighted")}

    if estimator(name) != "weighted":
        return None
    twins = [
        d for d in sorted(designs) if estimator(d) == "least_squares" and optics(d) == optics(name)
    ]
    return twins[0] if twins else None


def study_slice(cfg: Mapping, study: str) -> dict:
    """The config slice of a validation study: its section, the detector, photometry, LGS
    magnitudes and the seed."""
    return {
        "study": study,
        **cfg["studies"][study],
        "ron_electrons": cfg["detector"]["ron_electrons"],
        "photometry": cfg["photometry"],
        "magnitudes": cfg["lgs"]["magnitudes"],
        "seed": cfg["seed"],
    }


def closed_loop_slice(cfg: Mapping, system: str) -> dict:
    """The config slice of the end-to-end loops of one system (telescope + SH + pyramid)."""
    cl = cfg["closed_loop"]
    names = cl["systems"][system]
    return {
        "system": system,
        "science_samples": cl["science_samples"],
        "fit_alias_runs": cl["fit_alias_runs"],
        "convergence": cl["convergence"],
        "shack_hartmann": shack_hartmann_slice(cfg, names["shack_hartmann"]),
        "pyramid": pyramid_slice(cfg, names["pyramid"]),
        **_loop_environment(cfg),
        "seed": cfg["seed"],
    }


def prediction_loops_slice(cfg: Mapping, system: str, case: str) -> dict:
    """The config slice of a case's E2E loops on a prediction system's telescope
    (``predictions.loops``): what :func:`closed_loop_slice` gives a closed-loop system, with
    the prediction's sensor designs, the case's magnitudes and the number of screens."""
    names = cfg["predictions"]["systems"][system]
    runs = cfg["predictions"]["loops"]["cases"][case]
    cl = cfg["closed_loop"]
    return _case_sensors(
        case,
        {
            "system": system,
            "science_samples": cl["science_samples"],
            "convergence": cl["convergence"],
            "shack_hartmann": shack_hartmann_slice(cfg, names["shack_hartmann"]),
            "pyramid": pyramid_slice(cfg, names["pyramid"]),
            **_loop_environment(cfg),
            "seed": cfg["seed"],
            "magnitudes": [float(m) for m in runs["magnitudes"]],
            "screens": runs["screens"],
            "settle_frames": runs["settle_frames"],
            "frames": runs["frames"],
        },
    )


def _case_sensors(case: str, loop_slice: dict) -> dict:
    """A loop slice without the Shack-Hartmann design for a pyramid case (its loops never read
    it): a change to the SH then reruns only the SH's loops."""
    if case.startswith("pwfs"):
        return {k: v for k, v in loop_slice.items() if k != "shack_hartmann"}
    return loop_slice


def _loop_environment(cfg: Mapping) -> dict:
    """What a loop of any system runs in: the atmosphere, the photometry, the detector's RON
    and the controller."""
    return {
        "atmosphere": cfg["atmosphere"],
        "photometry": cfg["photometry"],
        "ron_electrons": cfg["detector"]["ron_electrons"],
        "loop": cfg["loop"],
    }


def case_magnitudes(cfg: Mapping, system: str, case: str) -> list[float]:
    """The magnitudes of a closed-loop case's loops: ``lgs.magnitudes`` or ``ngs.magnitudes``
    (the pyramid-LGS case: the system's ``pwfs_lgs_magnitudes``, when set)."""
    mags = cfg[case.rsplit("_", 1)[1]]["magnitudes"]
    if case == "pwfs_lgs":
        mags = cfg["closed_loop"]["systems"][system].get("pwfs_lgs_magnitudes", mags)
    return [float(m) for m in mags]


def case_screens(cfg: Mapping, system: str, case: str) -> int:
    """The number of screens a closed-loop case's loops run on: ``closed_loop.screens`` (the
    pyramid-LGS case: the system's ``pwfs_lgs_screens``, when set)."""
    n = cfg["closed_loop"]["screens"]
    if case == "pwfs_lgs":
        n = cfg["closed_loop"]["systems"][system].get("pwfs_lgs_screens", n)
    return int(n)


def closed_loop_run_slice(cfg: Mapping, system: str, case: str) -> dict:
    """The config slice of a closed-loop case's runs: the system's slice (without the SH for a
    pyramid case), the case's number of screens (:func:`case_screens`) and the frames each loop
    averages (``closed_loop.frames``)."""
    run = {"screens": case_screens(cfg, system, case), "frames": cfg["closed_loop"]["frames"]}
    return _case_sensors(case, {**closed_loop_slice(cfg, system), **run})


def noise_model_slice(cfg: Mapping, system: str, case: str) -> dict:
    """The config slice of the residual noise model of one case of a closed-loop system: the
    system's slice, the model's settings (``closed_loop.noise_model``) and the case's
    magnitudes (those of its loops)."""
    return _case_sensors(
        case,
        {
            **closed_loop_slice(cfg, system),
            "case": case,
            "magnitudes": case_magnitudes(cfg, system, case),
            "noise_model": cfg["closed_loop"]["noise_model"],
        },
    )


def loop_noise_slice(cfg: Mapping, system: str, case: str) -> dict:
    """The config slice of the loop-noise study of one case of a closed-loop system: the
    system's slice and the study's settings, with the case's magnitudes."""
    study = cfg["studies"]["loop_noise"]
    settings = {k: v for k, v in study.items() if k != "systems"}
    return {
        **closed_loop_slice(cfg, system),
        "study": {**settings, "magnitudes": list(study["systems"][system][case])},
    }


def fit_alias_slice(cfg: Mapping, system: str) -> dict:
    """What the fit + alias loops of a closed-loop system depend on: its slice without the SH
    and without the LGS (they run the pyramid with the NGS, without noise)."""
    out = {k: v for k, v in closed_loop_slice(cfg, system).items() if k != "shack_hartmann"}
    out["pyramid"] = {k: v for k, v in out["pyramid"].items() if k != "lgs"}
    return out


def prediction_slice(cfg: Mapping, name: str) -> dict:
    """The config slice of the model curves of a prediction system."""
    p = cfg["predictions"]
    system = p["systems"][name]
    tel = cfg["shack_hartmann"][system["shack_hartmann"]]["telescope"]
    return {
        "system": name,
        **system,
        "diameter_m": cfg["telescopes"][tel]["diameter_m"],
        **aperture_keys(cfg["telescopes"][tel]),
        "magnitudes": _grid(*p["magnitude_range"]),
        "limiting_fractions": p["limiting_fractions"],
        "lgs_return_magnitudes": p["lgs_return_magnitudes"],
        "ron_electrons": cfg["detector"]["ron_electrons"],
        "photometry": cfg["photometry"],
        "loop": cfg["loop"],
    }


def sensor_noise_model_slice(cfg: Mapping, case: str, design: str) -> dict:
    """The config slice of the residual noise model of one sensor design in one case
    (``sh_lgs``: a Shack-Hartmann design; ``pwfs_lgs``, ``pwfs_ngs``: a pyramid design), as the
    predictions use it: what its loops would be (its telescope, the atmosphere, the loop), the
    model's settings (``closed_loop.noise_model`` updated by ``predictions.noise_model``) and
    the coarse magnitude grid it is solved on. Its screens are the telescope's (``system``:
    the telescope's name), the same for every sensor on it. ``cross_talk`` concerns the NGS
    pyramid only: the other cases' slices leave it out, so that turning it on reruns only it."""
    p = cfg["predictions"]
    first, last, _ = p["magnitude_range"]
    settings = {k: v for k, v in p["noise_model"].items() if k not in ("systems", "variants")}
    model = {**cfg["closed_loop"]["noise_model"], **settings}
    if case != "pwfs_ngs":
        model.pop("cross_talk", None)
    if case == "sh_lgs":
        sensor = {"shack_hartmann": shack_hartmann_slice(cfg, design)}
    else:
        sensor = {"pyramid": pyramid_slice(cfg, design)}
    (only,) = sensor.values()
    return {
        "system": only["telescope"],
        "case": case,
        "science_samples": cfg["closed_loop"]["science_samples"],
        **sensor,
        **_loop_environment(cfg),
        "noise_model": model,
        "magnitudes": _grid(first, last, settings["magnitude_step"]),
    }


ESTIMATOR_NOISE_MODELS = (
    ("sh_lgs", "shack_hartmann"),
    ("sh_lgs", "matched_filter"),
    ("pwfs_lgs", "pyramid"),
)
"""The (case, role) of each residual noise model an estimators system reads."""


def noise_model_designs(cfg: Mapping) -> list[tuple[str, str]]:
    """The (case, design) pairs of ``predictions.noise_model.systems`` and of
    ``estimators.noise_model.systems`` (:data:`ESTIMATOR_NOISE_MODELS`), each once (systems
    that share a sensor share its noise model)."""
    pairs = [
        (case, cfg["predictions"]["systems"][name][family])
        for name in cfg["predictions"]["noise_model"]["systems"]
        for case, family in (
            ("sh_lgs", "shack_hartmann"),
            ("pwfs_lgs", "pyramid"),
            ("pwfs_ngs", "pyramid"),
        )
    ]
    e = cfg.get("estimators", {})
    pairs += [
        (case, e["systems"][name][role])
        for name in e.get("noise_model", {}).get("systems", [])
        for case, role in ESTIMATOR_NOISE_MODELS
    ]
    return list(dict.fromkeys(pairs))


def _grid(first: float, last: float, step: float) -> list[float]:
    """first, first + step, … up to last (included), rounded to 1e-6."""
    return [round(float(m), 6) for m in np.arange(first, last + step / 2, step)]


def estimators_slice(cfg: Mapping, name: str) -> dict:
    """The config slice of the estimators of one system: its designs' slices, the predictions'
    magnitude grid and thresholds, the coarse grid of the bounds and the tilts of the linear
    range (geometric, from 0.02″ to half the SH's field of view or ``linear_range_max_arcsec``)."""
    e = cfg["estimators"]
    system = e["systems"][name]
    p = cfg["predictions"]
    sh = shack_hartmann_slice(cfg, system["shack_hartmann"])
    first, last, _ = p["magnitude_range"]
    top = min(sh["fov_arcsec"] / 2, e["linear_range_max_arcsec"])
    n = e["linear_range_samples"]
    return {
        "system": name,
        **system,
        "diameter_m": sh["telescope_config"]["diameter_m"],
        **aperture_keys(sh["telescope_config"]),
        "magnitudes": _grid(*p["magnitude_range"]),
        "bound_magnitudes": _grid(first, last, e["bound_magnitude_step"]),
        "limiting_fractions": p["limiting_fractions"],
        "ron_electrons": cfg["detector"]["ron_electrons"],
        "photometry": cfg["photometry"],
        "loop": cfg["loop"],
        "shack_hartmann_config": sh,
        "matched_filter_config": shack_hartmann_slice(cfg, system["matched_filter"]),
        "pyramid_config": pyramid_slice(cfg, system["pyramid"]),
        "linear_range_tilts": [round(float(t), 6) for t in np.geomspace(0.02, top, n)],
    }


def estimators_loop_slice(cfg: Mapping, name: str) -> dict:
    """The config slice of the matched-filter SH's end-to-end loops of estimators system
    ``name``: its ``loop.closed_loop`` system's slice (screens, controller, seed: the WCoG
    loops' own) with the matched-filter design as the SH."""
    system = cfg["estimators"]["systems"][name]
    return {
        **closed_loop_run_slice(cfg, system["loop"]["closed_loop"], "sh_lgs"),
        "estimators_system": name,
        "shack_hartmann": shack_hartmann_slice(cfg, system["matched_filter"]),
    }


def ltao_slice(cfg: Mapping) -> dict:
    """The config slice of fig_CL_LTAO: the prediction system's grid and rule, the two designs."""
    lt = cfg["ltao"]
    return {
        **prediction_slice(cfg, lt["prediction"]),
        "pyramid": pyramid_slice(cfg, lt["pyramid"]),
        "shack_hartmann_design": lt["shack_hartmann"],
        "n_lgs": lt["n_lgs"],
        "sub_electron_ron": lt["sub_electron_ron"],
        "ron_sweep_electrons": lt["ron_sweep_electrons"],
    }


def telescope_slice(cfg: Mapping, name: str) -> dict:
    """The config slice the ``modes`` stage of telescope ``name`` reads."""
    return {
        "telescope": name,
        **cfg["telescopes"][name],
        "atmosphere": {k: cfg["atmosphere"][k] for k in ("r0_m", "r0_wavelength_m", "L0_m")},
        "wavelength_sensing_m": cfg["wavelength_sensing_m"],
    }


def claims_slice(cfg: Mapping, sensitivity_designs: Iterable[str]) -> dict:
    """The config slice of the claims table: the diameter of every system a claim may read
    (claims find their systems by diameter; the LTAO's prediction system first; the estimators
    systems), the prediction
    systems of the HARMONI study's SH designs, the photometry and the limiting-magnitude
    thresholds."""

    def diameter(family: str, design: str) -> float:
        return float(cfg["telescopes"][cfg[family][design]["telescope"]]["diameter_m"])

    return {
        "sensitivity": {d: diameter("pyramid", d) for d in sensitivity_designs},
        "closed_loop": {
            s: diameter("shack_hartmann", v["shack_hartmann"])
            for s, v in cfg["closed_loop"]["systems"].items()
        },
        # the LTAO's prediction system first: it stands for the paper's 40 m single sensors
        "predictions": {
            p: diameter("shack_hartmann", v["shack_hartmann"])
            for p, v in sorted(
                cfg["predictions"]["systems"].items(),
                key=lambda item: item[0] != cfg["ltao"].get("prediction"),
            )
        },
        # studies.harmoni: role → the prediction system of its SH design (None if there is none)
        "harmoni": {
            role: next(
                (
                    p
                    for p, v in cfg["predictions"]["systems"].items()
                    if design is not None and v["shack_hartmann"] == design
                ),
                None,
            )
            for role, design in (
                (r, cfg["studies"]["harmoni"].get(r))
                for r in ("shack_hartmann", "reference", "cropped")
            )
        },
        "estimators": {
            s: diameter("shack_hartmann", v["shack_hartmann"])
            for s, v in cfg.get("estimators", {}).get("systems", {}).items()
        },
        "photometry": cfg["photometry"],
        "limiting_fractions": cfg["predictions"]["limiting_fractions"],
    }
