"""The model of a case: the parts built from it, its coupled systems and its analyses.

The data flow reads top to bottom::

    case = aeroplate.Case.default()
    model = aeroplate.build(case)               # modes, lattice: built once, cached on disk
    eq = model.static(speed=20.0, alpha0_deg=1.0)
    fl = model.flutter(alpha0_deg=[0, 1, 2], speeds="5:40:0.5")
    res = model.simulate(speed=20.0, alpha0_deg=1.0, gust=gust, duration=4.0)

:meth:`Model.system` is the one way to build a coupled system; the analyses
(:mod:`aeroplate.analyses`) take that system and know nothing of the model.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import cache
from ._arrays import readonly
from .aero.coupling import AeroelasticCoupling, coupling
from .aero.rom import AeroSpectrum, ReducedAerodynamics, aero_spectrum
from .aero.vlm import SteadyAerodynamics, VortexLattice, build_lattice, steady_aerodynamics
from .aeroelastic import AERO_KINDS, CoupledSystem, StaticEquilibrium
from .aeroelastic.statespace import full_order, reduced_order
from .aeroelastic.system import reduced_aerodynamics
from .analyses.branches import refined_case
from .runtime import stage
from .analyses.flutter import FlutterResult, StabilityPoint, flutter_study, stability
from .analyses.lco_map import LcoMap, lco_map
from .analyses.lco import LimitCycle, limit_cycle
from .analyses.simulation import SimulationResult, simulate
from .case import Case
from .errors import CaseError
from .inputs import Range
from .structure import StructuralModel, load_or_build
from .runtime import blas_limited


@dataclass(frozen=True, eq=False)
class Model:
    """Built parts of a case.

    Attributes
    ----------
    case : the case it was built from
    structure : linear modes, von Karman coefficients and damping of the plate
    lattice : the discrete-time vortex lattice (A, B, T and load matrices; airspeed-free)
    """

    case: Case
    structure: StructuralModel
    lattice: VortexLattice

    use_cache: bool = True

    @functools.cached_property
    def coupling(self) -> AeroelasticCoupling:
        """Mode shapes and slopes at the lattice's collocation and load points (disk-cached)."""
        def compute():
            with stage("mode shapes at the lattice"):
                c = coupling(self.structure, self.lattice, self.case.geometry.planform_shape())
            return {k: getattr(c, k) for k in COUPLING_FIELDS}
        a = cache.cached_arrays("coupling", self._key(*STRUCTURE_AND_LATTICE), compute,
                                self.use_cache)
        return AeroelasticCoupling(**{k: readonly(a[k]) for k in COUPLING_FIELDS})

    @functools.cached_property
    def aero_spectrum(self) -> AeroSpectrum:
        """Ordered-Schur eigen-structure of the lattice propagator (disk-cached)."""
        def compute():
            with stage("aerodynamic spectrum (Schur form)"):
                sp = aero_spectrum(self.lattice)
            return {k: getattr(sp, k) for k in SPECTRUM_FIELDS}
        a = cache.cached_arrays("aero-spectrum", self._key("geometry", "lattice"), compute,
                                self.use_cache)
        return AeroSpectrum(**{k: readonly(a[k]) for k in SPECTRUM_FIELDS})

    @functools.cached_property
    def static_map(self) -> np.ndarray:
        """S = (A + B)^-1 T (n_unknowns, n_wing), the steady circulation per unit wing
        normal-wash: the aero-spectrum entry's ``S``, read alone from the disk cache.

        The coupled system needs only this of the spectrum when its ROM is in the cache;
        the whole entry of a refined lattice is 124 MB (its Schur vectors), ``S`` 10 MB.
        """
        if "aero_spectrum" not in self.__dict__ and self.use_cache:
            a = cache.load("aero-spectrum", self._key("geometry", "lattice"), fields=("S",))
            if a is not None:
                return readonly(a["S"])
        return self.aero_spectrum.S

    @functools.cached_property
    def sensor_shapes(self) -> dict[str, np.ndarray]:
        """Mode values (n,) at each named sensor point (disk-cached)."""
        sensors = self.case.geometry.sensors
        names = list(sensors)

        def compute():
            pts = np.array([sensors[k] for k in names], dtype=float).T
            return {"values": self.structure.shapes(pts).value}
        a = cache.cached_arrays("sensor-shapes", self._key(*STRUCTURE_SECTIONS), compute,
                                self.use_cache)
        return {k: readonly(a["values"][i]) for i, k in enumerate(names)}

    def _key(self, *sections: str) -> str:
        return self.case.key(*sections)

    @property
    def nonlinear_capable(self) -> bool:
        """Whether the structure has von Karman coefficients (imported modes have none)."""
        return bool(getattr(self.structure, "nonlinear_capable", True))

    @blas_limited
    def system(self, aero: str = "rom", *, n_aero_modes: int | None = None,
               rule: str | None = None, nonlinear: bool | None = None) -> CoupledSystem:
        """The coupled system with full-order (``"full"``) or ROM (``"rom"``) aerodynamics.

        The ROM uses the case's R_a and selection rule unless given.  ``nonlinear``: the
        von Karman terms on (None: on wherever the structure has them; imported modes
        refuse True).  Systems are memoized: asking twice returns the same object (and
        its memoized blocks).
        """
        if nonlinear is None:
            nonlinear = self.nonlinear_capable
        if aero not in AERO_KINDS:
            raise CaseError(f"aero must be one of {', '.join(map(repr, AERO_KINDS))}; "
                            f"got {aero!r}")
        if not isinstance(nonlinear, (bool, np.bool_)):
            raise CaseError(f"nonlinear must be True or False; got {nonlinear!r}")
        if nonlinear and not self.nonlinear_capable:
            from .structure.imported import NONLINEAR_REFUSAL
            raise CaseError(f"nonlinear analysis refused: {NONLINEAR_REFUSAL}")
        if n_aero_modes is not None and (isinstance(n_aero_modes, bool) or not isinstance(
                n_aero_modes, (int, np.integer))):
            raise CaseError(f"n_aero_modes must be a whole number of aerodynamic modes; got "
                            f"{n_aero_modes!r}")
        R = self.case.rom.n_aero_modes if n_aero_modes is None else int(n_aero_modes)
        rule = self.case.rom.selection if rule is None else rule
        if aero == "full":
            R, rule = 0, "all"
        return _system(self, aero, R, rule, bool(nonlinear))

    # -- analyses ----------------------------------------------------------------------

    @blas_limited
    def static(self, speed: float, alpha0_deg: float, nonlinear: bool | None = None,
               ) -> StaticEquilibrium:
        """Static aeroelastic equilibrium at (U m/s, alpha0 deg); ``nonlinear`` None: the
        von Karman terms on wherever the structure has them."""
        return self.system("rom", nonlinear=nonlinear).static(speed, alpha0_deg)

    @blas_limited
    def stability(self, speed: float, alpha0_deg: float, aero: str = "rom") -> StabilityPoint:
        """Linear stability about the static equilibrium at (U, alpha0)."""
        return stability(self.system(aero), speed, alpha0_deg, labelled=True)

    @blas_limited
    def flutter(self, alpha0_deg=(0.0,), speeds: Range | str | object = Range(5.0, 45.0, 0.5),
                aero: str = "rom", grid_check: bool = False, track: bool = True,
                converge: bool = False, progress=None) -> FlutterResult:
        """Flutter scans at each alpha0 (deg) over ``speeds`` (m/s): a :class:`Range`
        (default 5-45 m/s in 0.5), its text ``"5:45:0.5"``, or an ascending list of speeds.

        ``grid_check`` repeats every scan on a lattice twice as fine (slow); ``track``
        follows and classifies every eigenvalue branch; ``converge`` also scans on the
        lattices 4/3 and 2 times as fine and extrapolates each physical onset to the grid
        limit with its uncertainty (:mod:`aeroplate.analyses.convergence`; slow: the finer
        lattices' Schur forms, cached on disk).
        """
        from .inputs import grid as read_grid, speed, speed_bound
        bound = speed_bound(self.case.air.mach)
        U = read_grid(speeds, "speeds", positive=True, at_least=2,
                      each=lambda v, name: speed(v, name, maximum=bound))
        if np.any(np.diff(U) <= 0):
            raise CaseError(f"speeds must be ascending; got {speeds!r}")
        alphas = np.atleast_1d(alpha0_deg)
        if alphas.size == 0 or len(set(alphas.tolist())) != alphas.size:
            raise CaseError(f"alpha0_deg must be one angle or a list of distinct angles (deg); "
                            f"got {alpha0_deg!r}")
        fine = variant_model(refined_case(self.case)).system(aero) if grid_check else None
        result = flutter_study(self.system(aero), alpha0_deg, U, fine, build=variant_model,
                               track=track or converge, progress=progress)
        if converge:
            from .analyses.convergence import converged_boundaries
            converged, kms = converged_boundaries(self, [sc.alpha0_deg for sc in result.scans],
                                                  U, aero, variant_model, result.branches,
                                                  progress=progress)
            result = dataclasses.replace(result, converged=converged, converged_km=kms)
        return result

    @blas_limited
    def lco_map(self, alpha0_deg: float, speeds, direction: str = "up",
                aero: str = "rom") -> LcoMap:
        """LCO amplitude and frequency against airspeed, continuing the state
        (:func:`aeroplate.analyses.lco_map.lco_map`)."""
        return lco_map(self.system(aero, nonlinear=True), alpha0_deg, speeds,
                       direction)

    @blas_limited
    def simulate(self, speed: float, alpha0_deg: float, gust=None, duration: float = 4.0,
                 aero: str = "rom", nonlinear: bool = True, **kw) -> SimulationResult:
        """Gust response from the static equilibrium (:func:`aeroplate.analyses.simulation.simulate`)."""
        return simulate(self.system(aero, nonlinear=nonlinear), speed, alpha0_deg, gust,
                        duration, **kw)

    @blas_limited
    def limit_cycle(self, speed: float, alpha0_deg: float, duration: float = 4.0,
                    aero: str = "rom") -> LimitCycle:
        """Free response from the perturbed static state (:func:`aeroplate.analyses.lco.limit_cycle`)."""
        return limit_cycle(self.system(aero, nonlinear=True), speed, alpha0_deg,
                           duration)

    @blas_limited
    def lco(self, speed: float, alpha0_deg: float, duration: float = 4.0,
            aero: str = "rom") -> LimitCycle:
        """``aeroplate lco``: the free response from the perturbed static state (the same
        as :meth:`limit_cycle`)."""
        return self.limit_cycle(speed, alpha0_deg, duration, aero)

    @blas_limited
    def frequency_response(self, speed: float, alpha0_deg: float, frequencies,
                           direction: str = "up", amplitude_deg: float = 0.75,
                           run_duration: float = 3.0, method: str = "march",
                           phase: str = "continuous", aero: str = "rom", progress=None, **hb):
        """``aeroplate frequency-response``: tip RMS against gust frequency.

        ``frequencies`` (Hz): a :class:`Range`, its text ``"2:30:0.5"`` or a list.
        ``method="march"`` steps the nonlinear march through them (each run from the last
        one's end, ``direction`` up or down, ``run_duration`` s each;
        :func:`aeroplate.analyses.response.frequency_response`); ``"hb"`` continues the
        periodic solutions by harmonic balance over their range (``hb``: the options of
        :func:`aeroplate.analyses.harmonic_balance.frequency_response_hb`).
        """
        from .inputs import grid
        if method not in ("march", "hb"):
            raise CaseError(f"method must be 'march' or 'hb'; got {method!r}")
        system = self.system(aero, nonlinear=True)
        if method == "hb":
            from .analyses.harmonic_balance import frequency_response_hb
            f = grid(frequencies, "frequencies")
            hb.setdefault("stability", aero == "rom")
            return frequency_response_hb(system, speed, alpha0_deg, float(f.min()),
                                         float(f.max()), amplitude_deg=amplitude_deg, **hb)
        if hb:
            raise CaseError(f"{', '.join(hb)} appl{'ies' if len(hb) == 1 else 'y'} to "
                            f"method='hb'")
        from .analyses.response import frequency_response
        return frequency_response(system, speed, alpha0_deg, frequencies, direction,
                                  amplitude_deg, run_duration, progress=progress, phase=phase)

    @blas_limited
    def gust_envelope(self, speed: float, alpha0_deg: float, gradients_m, **options):
        """``aeroplate gust-envelope``: peak responses to 1-cosine gusts over gust gradients
        H (m), and the tuned gust (:func:`aeroplate.analyses.gust_envelope.gust_envelope`)."""
        from .analyses.gust_envelope import gust_envelope
        return gust_envelope(self.system("rom", nonlinear=True), speed, alpha0_deg, gradients_m,
                             **options)

    @blas_limited
    def turbulence_response(self, speed: float, alpha0_deg: float, scale_m: float,
                            sigma_m_s: float, spectrum: str = "von-karman",
                            realizations: int = 16, duration: float = 30.0, seed: int = 0,
                            transient_s: float | None = None):
        """``aeroplate turbulence-response``: the tip's response to continuous turbulence,
        linear PSD beside linear and nonlinear Monte Carlo
        (:func:`aeroplate.analyses.random_response.turbulence_response`)."""
        from .analyses.random_response import turbulence_response
        return turbulence_response(self.system("rom", nonlinear=True),
                                   self.system("rom", nonlinear=False),
                                   speed, alpha0_deg, spectrum, scale_m, sigma_m_s,
                                   realizations, duration, seed, transient_s)

    @blas_limited
    def modes(self, convergence: bool = False, fit_targets_hz=None):
        """``aeroplate modes``: the plate's modes (against the published FE model and test
        for the reference wing), optionally their mesh convergence and an (E, nu) fit."""
        from .structure.report import modes_report
        return modes_report(self.case, self.structure, convergence, fit_targets_hz)

    @blas_limited
    def aero(self, alpha0_deg: float):
        """``aeroplate aero``: the rigid plate's steady lift and centre of pressure beside
        their grid limit (:func:`aeroplate.aero.report.steady_report`)."""
        from .aero.report import steady_report
        return steady_report(self.case, alpha0_deg)

    @blas_limited
    def steady_aerodynamics(self, alpha0_deg: float) -> SteadyAerodynamics:
        """Steady lift and centre of pressure of the rigid flat plate at alpha0 (deg)."""
        return steady_aerodynamics(self.lattice, self.case.geometry.planform_shape(), alpha0_deg)


STRUCTURE_SECTIONS = ("geometry", "material", "fe", "modes")
STRUCTURE_AND_LATTICE = (*STRUCTURE_SECTIONS, "lattice")
COUPLING_FIELDS = ("collocation_value", "collocation_slope", "load_value", "extrapolated")
SPECTRUM_FIELDS = ("T", "Q", "eigenvalues", "block_start", "block_size", "G", "S")
ROM_FIELDS = ("Z", "X", "W", "S", "G", "eigenvalues", "sep")


@functools.lru_cache(maxsize=64)
def _aero(model: Model, aero: str, n_aero_modes: int, rule: str):
    if aero == "full":
        return full_order(model.aero_spectrum)

    def compute():
        spectrum, lattice, shapes = model.aero_spectrum, model.lattice, model.coupling
        with stage(f"aerodynamic ROM ({n_aero_modes} modes, {rule})"):
            red = reduced_aerodynamics(spectrum, lattice, shapes, n_aero_modes, rule)
        return {k: np.asarray(getattr(red, k)) for k in ROM_FIELDS}
    sections = STRUCTURE_AND_LATTICE if rule == "participation" else ("geometry", "lattice")
    a = cache.cached_arrays("rom", f"{model.case.key(*sections)}|{n_aero_modes}|{rule}", compute,
                            model.use_cache)
    red = ReducedAerodynamics(**{k: readonly(a[k]) for k in ROM_FIELDS if k != "sep"},
                              sep=float(a["sep"]), rule=rule, n_modes=int(n_aero_modes))
    return reduced_order(red)


@functools.lru_cache(maxsize=64)
def _system(model: Model, aero: str, n_aero_modes: int, rule: str,
            nonlinear: bool) -> CoupledSystem:
    return CoupledSystem(model.case, model.structure, model.lattice, model.coupling,
                         model.static_map, _aero(model, aero, n_aero_modes, rule),
                         model.sensor_shapes, nonlinear)


@functools.lru_cache(maxsize=8)
def variant_model(case: Case) -> Model:
    """The model of a variant case (another load point, a finer lattice), memoized; the
    analyses build these themselves, so the variant's case warnings are not the user's."""
    return build(case, warn=False)


@blas_limited
def build(case: Case | None = None, use_cache: bool = True, warn: bool = True) -> Model:
    """Build (or load from the disk cache) the model of a case; the default case if None.

    With ``warn`` the case's warnings (:meth:`aeroplate.Case.warnings`: what a wing other
    than the reference wing inherited from it) are issued, once per message.

    Examples
    --------
    >>> import aeroplate
    >>> model = aeroplate.build(aeroplate.Case.default())
    >>> round(float(model.structure.frequencies_hz[1]), 1)
    30.2
    """
    case = Case.default() if case is None else case
    if isinstance(case, (str, Path)):  # a case file
        case = Case.from_toml(case)
    if not isinstance(case, Case):
        raise CaseError(f"build needs a Case, a case file path or None; got "
                        f"{type(case).__name__}")
    import warnings

    from .errors import AeroplateWarning
    for text in case.warnings() if warn else ():  # once per message (one CLI line)
        warnings.warn(text, AeroplateWarning, stacklevel=3)
    if case.modes.source == "file":
        from .structure.imported import imported_modes
        with stage("imported modes (surface spline)"):
            structure = imported_modes(case)
    else:
        structure = load_or_build(case, use_cache=use_cache)
    with stage("vortex lattice"):
        lattice = build_lattice(case.geometry.planform_shape(), case.lattice, case.air.mach)
    return Model(case=case, structure=structure, lattice=lattice, use_cache=use_cache)

