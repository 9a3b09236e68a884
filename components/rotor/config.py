"""Configuration of component A (the articulated rotor) and the blade properties derived from it.

Non-dimensional throughout (DESIGN.md section 1): lengths by R, velocities by Omega R, time by
1/Omega, air density rho = 1. In these units the Lock number gamma = rho a c R^4 / I_beta gives the
flap inertia of one blade about its flap hinge directly as

    I_beta / (rho R^5) = a c / gamma,

with a the small-angle lift-curve slope and c = sigma pi / N the chord. The paper scales I_beta by
rho A R^3 = pi rho R^5 and writes gamma = a c / (pi I_beta): the same number. The blade is a
slender rigid beam of uniform mass per unit length m from the hinge (r = e) to the tip (r = 1);
with L = 1 - e its length from the hinge,

    I_beta = m L^3 / 3,   S_beta = m L^2 / 2 (first moment about the hinge),   M_b = m L,

and the lag inertia equals the flap inertia (a slender beam has no inertia about its own axis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from components.common import param

#: Eq. 20 (NACA 0012 correlation): C_L = [1 + A (1 + cos a) exp(-B |tan(a/2)|^C)] sin 2a; the
#: one statement of its constants (components.rotor.kernels, components.analytic)
EQ20_A = 0.9325
EQ20_B = 1108.8
EQ20_C = 4.9222
#: small-angle lift-curve slope of Eq. 20: d C_L / d alpha at 0 = 2 (1 + 2 A) per radian
EQ20_LIFT_SLOPE = 2.0 * (1.0 + 2.0 * EQ20_A)

LIFT_MODELS = ("eq20", "linear", "linear_small_angle")
INFLOW_MODELS = ("external", "none", "uniform", "dynamic")
SPACINGS = ("uniform", "tip_cosine")


@dataclass
class RotorConfig:
    """All parameters of the rotor component A (see docs/rotor.md for the equations)."""

    # -- layout (fixes port sizes) ----------------------------------------------------------------
    n_blades: int = param(3, "1", "number of blades N", structural=True)
    n_stations: int = param(20, "1", "lifting-line collocation points per blade", structural=True)

    # -- rotor geometry and mass ------------------------------------------------------------------
    solidity: float = param(0.05, "1", "rotor solidity sigma = N c / pi (c = chord / R)")
    lock_number: float = param(4.8, "1", "Lock number gamma = rho a c R^4 / I_beta, with "
                                         "a = lift_slope; fixes the blade flap inertia")
    hinge_offset: float = param(0.056, "R", "collocated flap and lag hinge offset e")
    root_cutout: float = param(0.15, "R", "radius where the lifting part of the blade starts "
                                          "(must be >= hinge_offset)")
    twist: float = param(0.0, "rad/R", "linear twist: theta = ... + twist * r (0 matches "
                                       "Eqs. 8-11)")
    station_spacing: str = param("uniform", "1", "collocation spacing: 'uniform' equal "
                                 "segments, 'tip_cosine' r = r0 + (1 - r0) sin(pi j / (2 n))",
                                 choices=SPACINGS)

    # -- flight condition -------------------------------------------------------------------------
    mu: float = param(0.0, "1", "advance ratio; free stream (-mu, 0, 0)")

    # -- lag degree of freedom --------------------------------------------------------------------
    lag_dof: bool = param(True, "1", "lag degree of freedom active (False locks zeta = 0)")
    lag_damping: float = param(0.2, "1", "lag damper coefficient C_zeta / (I_beta Omega); 0.2 is "
                                         "33 % of critical at the e = 0.056 lag frequency")
    lag_stiffness: float = param(0.0, "1", "lag hinge spring K_zeta / (I_beta Omega^2)")

    # -- aerodynamics -----------------------------------------------------------------------------
    aerodynamics: bool = param(True, "1", "aerodynamic loads on (False: vacuum, for structural "
                                          "checks)")
    lift_model: str = param("eq20", "1", "section lift: 'eq20' (paper Eq. 20), 'linear' "
                            "(a alpha, full angles), 'linear_small_angle' (classical "
                            "blade element, Eq. 1)", choices=LIFT_MODELS)
    lift_slope: float = param(EQ20_LIFT_SLOPE, "1/rad", "lift-curve slope a of the linear models "
                                                        "and of the Lock number")
    cd0: float = param(0.008, "1", "profile drag at zero lift (NACA 0012, Re ~ 3e6)")
    cd2: float = param(0.15, "1", "attached-flow drag rise: c_d = cd0 + cd2 sin^2 alpha")
    cd_separated: float = param(2.0, "1", "separated-flow drag: c_d -> cd_separated sin^2 alpha "
                                          "(flat plate) as Eq. 20's attached-flow factor -> 0")

    # -- inflow -----------------------------------------------------------------------------------
    inflow_model: str = param("external", "1", "'external': only the v_wake and v_vortex inputs; "
                              "'none': v_wake ignored (literal Eq. 19), v_vortex kept; "
                              "'uniform': momentum (Glauert) inflow added to the inputs; "
                              "'dynamic': Pitt-Peters 3-state inflow added to the inputs",
                              choices=INFLOW_MODELS)
    uniform_inflow_lag: float = param(0.5, "1/Omega", "time constant of the first-order lag "
                                                      "that closes the 'uniform' momentum "
                                                      "loop (the periodic state is unaffected)")

    probe_timing: str = param("midstep", "1", "where probe_x samples the step that will use "
                              "it: 'midstep' (default, docs/architecture.md: positions at "
                              "t + 1.5 dt, the middle of that step, so the held input has an "
                              "O(dt^2) azimuth error) or 'end' (positions at t + dt, which "
                              "leaves an O(dt) half-step azimuth lag)",
                              choices=("end", "midstep"))

    # -- integration ------------------------------------------------------------------------------
    max_substep: float = param(0.1, "1/Omega", "largest RK4 sub-step inside one do_step")
    initial_step: float = param(2.0 * math.pi / 72.0, "1/Omega", "step length assumed by "
                                "initialize for the probe_x / ll_x1 prediction (set it to the "
                                "master's macro step); later steps use the last dt")

    # -- initial controls (start values of the control inputs) ------------------------------------
    theta0: float = param(0.0, "rad", "initial collective pitch")
    theta1c: float = param(0.0, "rad", "initial lateral cyclic (theta = ... + theta1c cos psi)")
    theta1s: float = param(0.0, "rad", "initial longitudinal cyclic (theta = ... + theta1s sin "
                                       "psi)")


def validate_config(config: RotorConfig, kind: str = "Rotor") -> None:
    """Physical ranges of a RotorConfig; ValueError naming the field and the value."""
    def bad(name, why):
        raise ValueError(f"{kind}.validate_config: {name}={getattr(config, name)!r} {why}")

    for name in ("n_blades", "n_stations"):
        if isinstance(getattr(config, name), bool) or not isinstance(getattr(config, name), int):
            bad(name, "must be an integer")
    for name in ("solidity", "lock_number", "hinge_offset", "root_cutout", "twist", "mu",
                 "lag_damping", "lag_stiffness", "lift_slope", "cd0", "cd2", "cd_separated",
                 "uniform_inflow_lag", "max_substep", "initial_step", "theta0", "theta1c",
                 "theta1s"):
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            bad(name, "must be a finite number")
    if config.n_blades < 2:
        bad("n_blades", "must be >= 2")
    if config.n_stations < 1:
        bad("n_stations", "must be >= 1")
    if config.solidity <= 0.0:
        bad("solidity", "must be > 0")
    if config.lock_number <= 0.0:
        bad("lock_number", "must be > 0")
    if not 0.0 <= config.hinge_offset < 0.3:
        bad("hinge_offset", "must lie in [0, 0.3)")
    if not config.hinge_offset <= config.root_cutout < 1.0:
        bad("root_cutout", f"must lie in [hinge_offset={config.hinge_offset}, 1)")
    if config.mu < 0.0:
        bad("mu", "must be >= 0")
    if config.lag_damping < 0.0:
        bad("lag_damping", "must be >= 0")
    if config.lag_stiffness < 0.0:
        bad("lag_stiffness", "must be >= 0")
    if config.lift_slope <= 0.0:
        bad("lift_slope", "must be > 0")
    for name in ("cd0", "cd2", "cd_separated"):
        if getattr(config, name) < 0.0:
            bad(name, "must be >= 0")
    if config.uniform_inflow_lag <= 0.0:
        bad("uniform_inflow_lag", "must be > 0")
    if config.max_substep <= 0.0:
        bad("max_substep", "must be > 0")
    if config.initial_step <= 0.0:
        bad("initial_step", "must be > 0")


@dataclass(frozen=True)
class BladeProperties:
    """Derived blade data (non-dimensional, rho = 1)."""

    chord: float        # c = sigma pi / N
    inertia: float      # I_beta about the hinge = a c / gamma
    first_moment: float  # S_beta = m L^2 / 2
    mass: float         # M_b = m L
    length: float       # L = 1 - e
    flap_frequency: float  # nu_beta = sqrt(1 + e S / I) per rev (vacuum)
    lag_frequency: float   # nu_zeta = sqrt(e S / I + K_zeta / I) per rev (vacuum, no damper)


def blade_properties(config: RotorConfig) -> BladeProperties:
    chord = config.solidity * math.pi / config.n_blades
    inertia = config.lift_slope * chord / config.lock_number
    length = 1.0 - config.hinge_offset
    m = 3.0 * inertia / length ** 3
    first_moment = 0.5 * m * length ** 2
    ratio = config.hinge_offset * first_moment / inertia   # = 3 e / (2 (1 - e))
    return BladeProperties(chord=chord, inertia=inertia, first_moment=first_moment,
                           mass=m * length, length=length,
                           flap_frequency=math.sqrt(1.0 + ratio),
                           lag_frequency=math.sqrt(ratio + config.lag_stiffness))


def rigid_blade_points(psi: float, radii, n_blades: int):
    """Points at the given radii on the undeflected blades of a rotor at azimuth psi, shape
    (n_blades, len(radii), 3): blade k at psi_k = psi + 2 pi k / N, span axis
    (-cos psi_k, -sin psi_k, 0) (DESIGN.md section 1). For driving W or V with a prescribed
    rotor; the rotor's own kernels add flap and lag."""
    import numpy as np

    r = np.asarray(radii, dtype=float)
    pk = psi + 2.0 * np.pi * np.arange(n_blades)[:, None] / n_blades
    return np.stack([-np.cos(pk) * r, -np.sin(pk) * r, np.zeros_like(pk * r)], axis=-1)


def station_nodes(config: RotorConfig):
    """Radial positions of the n_stations + 1 segment end nodes (root cutout to tip) and of the
    n_stations collocation points (segment midpoints), on the undeflected blade."""
    import numpy as np

    n = config.n_stations
    r0 = config.root_cutout
    j = np.arange(n + 1, dtype=float)
    if config.station_spacing == "uniform":
        nodes = r0 + (1.0 - r0) * j / n
    else:
        # clusters segments towards the tip, where the load falls to zero
        nodes = r0 + (1.0 - r0) * np.sin(0.5 * np.pi * j / n)
    nodes[-1] = 1.0
    mids = 0.5 * (nodes[1:] + nodes[:-1])
    return nodes, mids
