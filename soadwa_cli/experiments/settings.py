"""The settings an algorithm runs with: a config's sections with its profile filled in
(:func:`apply_profile`, at load), then the algorithm's own profile and overrides
(:func:`algorithm_settings` for ``global_planner`` and ``dwa``, :func:`navigation_settings` for
``navigation``), validated like the config itself."""

from __future__ import annotations

from soadwa_cli.errors import InputError
from soadwa_cli.experiments import schema
from soadwa_cli.experiments.profiles import PROFILE_NAMES, PROFILE_SECTIONS, profile_defaults
from soadwa_cli.experiments.spec import GlobalPlannerConfig
from soadwa_cli.local_planning.dwa import DWAConfig
from soadwa_cli.sim.navigation import NavigationConfig


def apply_profile(data: dict, source: str) -> dict:
    """Fill in the keys that the config's profile (default: article) sets and the config leaves out."""
    profile = data.get("profile", "article")
    if profile not in PROFILE_NAMES:
        raise InputError(f"key 'profile': expected one of {', '.join(PROFILE_NAMES)}, got {profile!r}", source=source)
    out = dict(data)
    for section in PROFILE_SECTIONS:
        given = data.get(section)
        if given is not None and not isinstance(given, dict):
            continue  # the schema reports the wrong type
        connectivity = (given or {}).get("connectivity", 4)
        out[section] = {**profile_defaults(profile, section, connectivity), **(given or {})}
    return out


def algorithm_settings(cfg: "ExperimentConfig", spec, where: str | None = None
                       ) -> tuple[GlobalPlannerConfig, DWAConfig]:
    """The global-planner and DWA settings that algorithm `spec` runs with in `cfg`.

    From the least to the most specific: the config's sections (its profile filled in), the
    algorithm's own profile, the algorithm's own overrides. Validated like the config itself;
    errors name the key ``<where>.<section>.<key>`` (default ``where``: ``algorithms.<name>``).
    """
    out = []
    for section, cls in (("global_planner", GlobalPlannerConfig), ("dwa", DWAConfig)):
        base = schema.to_dict(getattr(cfg, section))
        overrides = dict(getattr(spec, section))
        if spec.profile is not None:
            base.update(profile_defaults(spec.profile, section, overrides.get("connectivity", base.get("connectivity"))))
        if "weights" in overrides and isinstance(overrides["weights"], dict):
            overrides["weights"] = {**base.get("weights", {}), **overrides["weights"]}
        base.update(overrides)
        out.append(schema.build(cls, base, f"{where or 'algorithms.' + spec.name}.{section}",
                                cfg.source or "<config>"))
    return out[0], out[1]


def navigation_settings(cfg: "ExperimentConfig", spec, where: str | None = None) -> NavigationConfig:
    """The ``navigation`` settings algorithm `spec` runs with in `cfg`, layered as by :func:`algorithm_settings`."""
    base = schema.to_dict(cfg.navigation)
    if spec.profile is not None:
        base.update(profile_defaults(spec.profile, "navigation"))
    base.update(dict(getattr(spec, "navigation", {}) or {}))
    return schema.build(NavigationConfig, base, f"{where or 'algorithms.' + spec.name}.navigation",
                        cfg.source or "<config>")
