"""The `[satellite]` table of a mission: the femto-satellite in orbit
(docs/satellite.md). Every key is optional; missions/wikisat-orbit.toml
documents each default and where it comes from. An unknown key is an error
naming the key and its line.
"""
from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass, field

import numpy as np

from ..tomlsource import Table, TomlDocument
from .config import _gyro, _mounting
from .sensors.hmc5883l import MagSpec
from .sensors.itg3200 import GyroSpec
from .satlaw import COIL_DIPOLE_A_M2

N_PRIZE_ORBITS = 9                 # the N-Prize's proof: nine orbits
DEFAULT_GEOMETRY = "wikisat-v3.toml"


@dataclass(frozen=True)
class OrbitElements:
    """The starting orbit, about the planet's equator (angles from the
    equinox, the node of the equator on the simulator's XY plane)."""
    perigee_km: float = 249.2
    apogee_km: float = 655.2
    inclination_deg: float = 28.4
    raan_deg: float = 0.0
    argp_deg: float = 0.0
    true_anomaly_deg: float = 0.0


@dataclass(frozen=True)
class SatelliteSettings:
    inertia: np.ndarray                        # kg m^2, body axes, about the centre of mass
    geometry_source: str = ""
    geometry_mass_kg: float = 0.0
    elements: OrbitElements | None = OrbitElements()   # None: from a launch run (--from)
    orbits: float = float(N_PRIZE_ORBITS)
    physics_dt_s: float = 1.0
    seed: int = 1
    initial_rate_deg_s: float = 10.0
    rate_axis: tuple[float, float, float] | None = None   # None: random (seeded)
    initial_attitude: str = "nadir"            # +Y down, +Z along the velocity; or "random"
    coil_dipole_A_m2: float = COIL_DIPOLE_A_M2
    residual_dipole_A_m2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cp_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)   # centre of pressure - CoM, body
    cd: float | None = None                    # None: the mission's [payload] cd
    area_m2: float | None = None               # None: the mission's [payload] reference area
    reentry_km: float = 80.0                   # the run ends below this altitude
    field_step_s: float = 10.0                 # the track's sample spacing (field, density)
    field_window_s: float = 600.0              # how far ahead each batch reaches
    detumbled_deg_s: float = 1.0
    pointing_deg: float = 0.043                # the camera's requirement (half a pixel)
    pointing_hold_s: float = 14.0              # ... held for one tile
    gyro: GyroSpec = GyroSpec()
    magnetometer: MagSpec | None = None        # None: no magnetometer on the bus
    temperature_c: float = 20.0
    mounting: np.ndarray = field(default_factory=lambda: np.eye(3))


_TOP = {"geometry", "orbits", "physics_dt_s", "seed", "initial_rate_deg_s", "rate_axis",
        "initial_attitude", "coil_dipole_A_m2", "residual_dipole_A_m2", "cp_offset_m", "cd",
        "area_m2", "reentry_km", "field_step_s", "field_window_s", "detumbled_deg_s",
        "pointing_deg", "pointing_hold_s", "temperature_c", "mounting", "orbit", "gyro",
        "magnetometer", "start"}


def geometry_inertia(path: pathlib.Path) -> tuple[np.ndarray, float]:
    """The inertia tensor (about the centre of mass) and mass of a body
    geometry file, with the model code `moonloop analyze inertia` uses."""
    from ..analysis.inertia import Body
    body = Body.from_toml(path)
    return body.inertia_tensor(), body.mass()


def parse_satellite(doc: TomlDocument, origin: str) -> SatelliteSettings | None:
    """The [satellite] table of a mission document, or None without one.
    Raises TomlInputError naming the key and its line."""
    root = Table.root(doc).sub("satellite")
    if root is None:
        return None
    root.reject_unknown(_TOP)
    base = pathlib.Path(origin).parent
    geometry = root.string("geometry", DEFAULT_GEOMETRY)
    gpath = (base / geometry) if not pathlib.Path(geometry).is_absolute() else pathlib.Path(geometry)
    if not gpath.is_file():
        raise root.error(f"[satellite] geometry {geometry!r}: no such file ({gpath})", "geometry")
    try:
        inertia, gmass = geometry_inertia(gpath)
    except Exception as e:        # the geometry file's own error, named
        raise root.error(f"[satellite] geometry {geometry!r}: {e}", "geometry") from None
    orbits = root.number("orbits", float(N_PRIZE_ORBITS), positive=True)
    if orbits < N_PRIZE_ORBITS:
        raise root.error(f"[satellite] orbits {orbits:g}: the N-Prize needs at least "
                         f"{N_PRIZE_ORBITS} (a shorter run: moonloop run --duration)", "orbits")
    start = root.string("start", "elements")
    if start not in ("elements", "launch-run"):
        raise root.error(f"[satellite] start must be 'elements' or 'launch-run', not {start!r}",
                         "start")
    elements = _elements(root.sub("orbit")) if start == "elements" else None
    axis = root.vector("rate_axis", 3, None)
    if axis is not None and not math.hypot(*axis) > 0:
        raise root.error("[satellite] rate_axis must not be zero", "rate_axis")
    attitude = root.string("initial_attitude", "nadir")
    if attitude not in ("random", "nadir"):
        raise root.error(f"[satellite] initial_attitude must be 'random' or 'nadir', "
                         f"not {attitude!r}", "initial_attitude")
    mounting = _mounting(root)
    step = root.number("field_step_s", 10.0, positive=True, at_most=60.0)
    window = root.number("field_window_s", 600.0, positive=True, at_most=3600.0)
    if window < 4 * step:
        raise root.error(f"[satellite] field_window_s {window:g} must be at least four "
                         f"field steps ({4 * step:g} s)", "field_window_s")
    return SatelliteSettings(
        inertia=inertia, geometry_source=str(gpath), geometry_mass_kg=gmass,
        elements=elements, orbits=orbits,
        physics_dt_s=root.number("physics_dt_s", 1.0, positive=True, at_most=1.0),
        seed=root.integer("seed", 1, minimum=0),
        initial_rate_deg_s=root.number("initial_rate_deg_s", 10.0, non_negative=True),
        rate_axis=axis, initial_attitude=attitude,
        coil_dipole_A_m2=root.number("coil_dipole_A_m2", COIL_DIPOLE_A_M2, non_negative=True),
        residual_dipole_A_m2=root.vector("residual_dipole_A_m2", 3, (0.0, 0.0, 0.0)),
        cp_offset_m=root.vector("cp_offset_m", 3, (0.0, 0.0, 0.0)),
        cd=root.number("cd", None, positive=True) if root.has("cd") else None,
        area_m2=root.number("area_m2", None, positive=True) if root.has("area_m2") else None,
        reentry_km=root.number("reentry_km", 80.0, non_negative=True),
        field_step_s=step, field_window_s=window,
        detumbled_deg_s=root.number("detumbled_deg_s", 1.0, positive=True),
        pointing_deg=root.number("pointing_deg", 0.043, positive=True),
        pointing_hold_s=root.number("pointing_hold_s", 14.0, positive=True),
        gyro=_gyro(root.sub("gyro"), mounting),
        magnetometer=_magnetometer(root.sub("magnetometer"), mounting),
        temperature_c=root.number("temperature_c", 20.0), mounting=mounting)


def _elements(t: Table | None) -> OrbitElements:
    d = OrbitElements()
    if t is None:
        return d
    t.reject_unknown({"perigee_km", "apogee_km", "inclination_deg", "raan_deg", "argp_deg",
                      "true_anomaly_deg"})
    perigee = t.number("perigee_km", d.perigee_km, positive=True)
    apogee = t.number("apogee_km", d.apogee_km, positive=True)
    if apogee < perigee:
        raise t.error(f"[satellite.orbit] apogee_km {apogee:g} is below perigee_km {perigee:g}",
                      "apogee_km")
    inc = t.number("inclination_deg", d.inclination_deg)
    if not 0.0 <= inc <= 180.0:
        raise t.error(f"[satellite.orbit] inclination_deg must be within 0..180, not {inc:g}",
                      "inclination_deg")
    return OrbitElements(perigee, apogee, inc, t.number("raan_deg", d.raan_deg),
                         t.number("argp_deg", d.argp_deg),
                         t.number("true_anomaly_deg", d.true_anomaly_deg))


def _magnetometer(t: Table | None, mounting: np.ndarray) -> MagSpec | None:
    if t is None:
        return None
    t.reject_unknown({"enabled", "gain_lsb_per_gauss", "noise_gauss", "output_rate_hz",
                      "offset_sigma_gauss"})
    if not t.get("enabled", True):
        return None
    d = MagSpec()
    gain = t.number("gain_lsb_per_gauss", d.gain_lsb_per_gauss, positive=True)
    from .sensors.hmc5883l import GAINS_LSB_PER_GAUSS
    if gain not in GAINS_LSB_PER_GAUSS:
        raise t.error(f"[satellite.magnetometer] gain_lsb_per_gauss {gain:g} is not one of the "
                      f"part's gains ({', '.join(f'{g:g}' for g in GAINS_LSB_PER_GAUSS)})",
                      "gain_lsb_per_gauss")
    return MagSpec(gain, t.number("noise_gauss", d.noise_gauss, non_negative=True),
                   t.number("output_rate_hz", d.output_rate_hz, positive=True, at_most=75.0),
                   t.number("offset_sigma_gauss", d.offset_sigma_gauss, non_negative=True),
                   mounting)
