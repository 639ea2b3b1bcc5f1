"""ISO/TS 15066:2016 speed limits for transient contact, from the robot's reflected mass.

Annex A models a contact as a spring of stiffness ``k`` between the human body region (effective mass ``m_H``)
and the robot (reflected mass ``m_R``): ``v_max = F_max / sqrt(mu k)``, ``mu = (1/m_H + 1/m_R)^-1``, with the
transient force limit twice the quasi-static one (Tables A.2 and A.3). The values come from the core crate.
"""

from ._rmplan import (
    iso15066_body_regions,
    iso15066_max_transient_speed,
    iso15066_reduced_mass,
    iso15066_speed_limits,
)

__all__ = ["body_regions", "max_transient_speed", "reduced_mass", "speed_limits"]


def body_regions() -> list[dict]:
    """The body regions of Annex A: ``region``, ``effective_mass_kg``, ``spring_constant_n_per_mm``,
    ``max_quasi_static_force_n``, ``max_transient_force_n`` and ``contact_discouraged`` (skull, forehead, face)."""
    return iso15066_body_regions()


def speed_limits(rm: float) -> list[dict]:
    """Speed limits of every body region for reflected mass ``rm`` (kg): the region's fields plus
    ``reduced_mass_kg`` and ``max_speed_m_s`` (the keys of ``rmplan iso15066 --json``)."""
    return iso15066_speed_limits(rm)


def max_transient_speed(region: str, rm: float) -> float:
    """Largest permissible transient-contact speed (m/s) with body region ``region`` (a name of
    :func:`body_regions`, e.g. ``"hands and fingers"``) for reflected mass ``rm`` (kg)."""
    return iso15066_max_transient_speed(region, rm)


def reduced_mass(human_kg: float, robot_kg: float) -> float:
    """Reduced mass ``(1/m_H + 1/m_R)^-1`` (kg) of a two-body contact."""
    return iso15066_reduced_mass(human_kg, robot_kg)
