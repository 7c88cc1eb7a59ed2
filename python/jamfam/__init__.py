"""jamfam from Python: jammed packings of bidisperse harmonic disks (and spheres), numpy in and out.

The engine is jamfam's C++ library (the module ``jamfam._jamfam``); this layer turns its
records into numpy arrays and documents every argument. Conventions (docs/packing-format.md,
../shared/notes/physics.md): a Lees-Edwards cell of side ``L`` (default 1) at shear strain
``gamma``, lattice vectors a1 = (L, 0), a2 = (gamma L, L) (3D: a3 = (0, 0, L)); energies in
units of the contact stiffness eps, lengths in units of L; contact forces of a jammed record are
its self-stress normalised to pressure P = 1 (repulsive > 0).

Every function that runs solvers releases the GIL; ``jam`` and ``shear`` stop within about a
second on Ctrl-C (KeyboardInterrupt), checked between seeds. Errors: a bad argument or a
malformed record raises ValueError naming it, a file problem OSError, a failure inside a
numeric library :class:`NumericError`. Results equal the CLI's for the same inputs, for any
thread count. See docs/python.md.
"""
from __future__ import annotations

import json
import math
import os
import sqlite3
import urllib.parse
from collections import namedtuple
from typing import Any, Iterable, NamedTuple, Optional, Sequence, Union

import numpy as np

from . import _jamfam

__all__ = [
    "Packing", "JamResult", "Family", "Catalogue", "NumericError", "CSR",
    "jam", "shear", "check", "relax", "energy", "gradient", "hessian", "contact_matrix", "trace",
    "defaults", "version",
]

version: str = _jamfam.version
NumericError = _jamfam.NumericError
NumericError.__doc__ = "A numeric library inside jamfam failed (not a property of the input)."

RecordLike = Union["Packing", str, dict]


# ----------------------------------------------------------------------------------------------
# Packings


class Packing:
    """One packing record (format ``jamfam.packing/1``) with numpy views of its fields.

    Build one with :meth:`from_record` (a record's JSON text or dict, e.g. a line the CLI
    wrote) or :meth:`from_arrays` (a bare configuration); every jamfam function returns them.
    The arrays are read-only: a packing is a value. :meth:`to_record` gives the record's text
    exactly as the CLI writes it.
    """

    __slots__ = ("_text", "_rec", "_cache")

    def __init__(self, text: str):
        """From a record's canonical text (use :meth:`from_record`, which validates)."""
        self._text = text
        self._rec = json.loads(text)
        self._cache: dict = {}

    @classmethod
    def from_record(cls, record: Union[str, dict]) -> "Packing":
        """A packing from a record: its JSON text (one line of a ``.jsonl`` file) or a dict.

        The text is parsed strictly (a key given twice, a number beyond double's range and
        invalid JSON raise ValueError); fields are checked by the functions that use them.
        """
        if isinstance(record, dict):
            text = json.dumps(_finite_or_raise(record, "record"), allow_nan=False)
        elif isinstance(record, str):
            text = record
        else:
            raise TypeError(f"record must be a JSON string or a dict, got {type(record).__name__}")
        return cls(_jamfam.canonical(text))

    @classmethod
    def from_arrays(cls, positions, diameters, gamma: float, L: float = 1.0) -> "Packing":
        """A bare configuration (no contacts, not certified) from arrays.

        positions: (N, D) Cartesian coordinates, D = 2 or 3, wrapped here into the cell;
        diameters: (N,) actual diameters; gamma: shear strain; L: cell side. phi is computed
        from the diameters. Use it as input to :func:`relax`, :func:`energy`, :func:`hessian`.
        """
        for name, v in (("positions", positions), ("diameters", diameters)):
            if np.iscomplexobj(v):  # float64 would drop the imaginary part in silence
                raise ValueError(f"{name} must be real, got complex values")
        x = np.array(positions, dtype=np.float64, copy=True)
        d = np.asarray(diameters, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] not in (2, 3):
            raise ValueError(f"positions must have shape (N, 2) or (N, 3), got {x.shape}")
        if d.shape != (x.shape[0],):
            raise ValueError(f"diameters must have shape ({x.shape[0]},), got {d.shape}")
        gamma, L = _number("gamma", gamma), _number("L", L)
        if not L > 0:
            raise ValueError(f"L (the cell side) must be > 0, got {L}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(d))):
            raise ValueError("positions and diameters must be finite")
        if not np.all(d > 0):
            raise ValueError(f"diameters must be > 0, got {d[~(d > 0)][0]} (particle {int(np.argmin(d > 0))})")
        n, dim = x.shape
        gamma, L = float(gamma) + 0.0, float(L)
        # Affine coordinates s = h^-1 x, y first (the Lees-Edwards order), then x with the tilt.
        s = x / L
        s[:, 0] -= gamma * s[:, 1]
        s -= np.floor(s)
        x = s * L
        x[:, 0] += gamma * x[:, 1]
        ball = math.pi / 4 if dim == 2 else math.pi / 6
        phi = float(np.sum(ball * d**dim)) / L**dim
        rec = {"format": "jamfam.packing/1", "dim": dim, "N": n, "L": L, "gamma": gamma, "phi": phi,
               "diameters": d.tolist(), "positions": x.tolist()}
        return cls.from_record(rec)

    def to_record(self) -> str:
        """The record's JSON text, one line, exactly as the CLI writes it (no newline)."""
        return self._text

    def to_dict(self) -> dict:
        """A copy of the record as a dict."""
        return json.loads(self._text)

    def _get(self, key: str, default: Any = None) -> Any:
        return self._rec.get(key, default)

    def _array(self, key: str, make):
        if key not in self._cache:
            a = make()
            a.setflags(write=False)
            self._cache[key] = a
        return self._cache[key]

    dim = property(lambda self: int(self._rec["dim"]), doc="Dimension D (2 disks, 3 spheres).")
    n = property(lambda self: int(self._rec["N"]), doc="Number of particles N.")
    L = property(lambda self: float(self._rec["L"]), doc="Cell side L.")
    gamma = property(lambda self: float(self._rec["gamma"]), doc="Shear strain gamma of the cell.")
    phi = property(lambda self: float(self._rec["phi"]), doc="Packing fraction (at the exact onset for jammed records).")
    network_key = property(lambda self: self._get("network_key", ""),
                           doc="Canonical contact-network key (the packing's identity); '' if none.")
    certificate = property(lambda self: dict(self._get("certificate", {})),
                           doc="The certificate (dict): certified, isostatic, hyperstatic, n_self_stresses, min_force, ...")
    provenance = property(lambda self: dict(self._get("provenance", {})),
                          doc="How the record was made (dict): seed, protocol, method, params, version.")
    stress = property(lambda self: dict(self._get("stress", {})),
                      doc="Virial stress at P = 1 (dict xx, xy, yy[, ...]); compression positive.")
    tau_over_p = property(lambda self: float(self._get("tau_over_p", math.nan)), doc="Stress anisotropy tau/P.")
    extra = property(lambda self: {k: v for k, v in self._rec.items() if k in ("protocol_stats", "trajectory",
                                                                           "protocol2", "relax")},
                     doc="Optional fields (protocol_stats, trajectory, protocol2, relax).")

    @property
    def certified(self) -> bool:
        """True if the record states a certified jammed packing (:func:`check` re-derives it)."""
        return bool(self._get("certificate", {}).get("certified", False))

    @property
    def positions(self) -> np.ndarray:
        """(N, D) float64 Cartesian positions, inside the cell."""
        return self._array("positions", lambda: np.array(self._rec["positions"], dtype=np.float64))

    @property
    def diameters(self) -> np.ndarray:
        """(N,) float64 actual diameters (the first N/2 small, ratio 1.4)."""
        return self._array("diameters", lambda: np.array(self._rec["diameters"], dtype=np.float64))

    @property
    def rattlers(self) -> np.ndarray:
        """Indices of the rattlers (int64; removed recursively for having < D + 1 contacts)."""
        return self._array("rattlers", lambda: np.array(self._get("rattlers", []), dtype=np.int64))

    @property
    def contacts(self) -> np.ndarray:
        """Backbone contacts as a structured array: i, j (int32), image (int32, (D,)), force (float64).

        r_c = x_j - x_i + image[0] a1 + image[1] a2 (+ image[2] a3); force: the P = 1 self-stress.

        A family's end (``Family.ends``: a vertex, a force zero, a rattler touching its cage)
        stores positions only: its contacts are read off them as the explore reads a vertex
        (pairs within 1e-11 of touching, rattlers removed), with force NaN, since the network
        there is not isostatic (at a new-contact vertex it is hyperstatic by one contact and
        its forces are a one-parameter family).
        """
        def make():
            dt = np.dtype([("i", np.int32), ("j", np.int32), ("image", np.int32, (self.dim,)), ("force", np.float64)])
            if self._get("family_end") is not None and "contacts" not in self._rec:
                return np.array([(i, j, tuple(im), np.nan) for i, j, im in _jamfam.touching(self._text)],
                                dtype=dt)
            cs = self._get("contacts", [])
            return np.array([(c["i"], c["j"], tuple(c["image"]), c["force"]) for c in cs], dtype=dt)
        return self._array("contacts", make)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Packing) and self._text == other._text

    def __hash__(self) -> int:
        return hash(self._text)

    def __repr__(self) -> str:
        c = self._get("certificate", {})
        end = self._get("family_end")
        if end is not None:  # a family's end: a vertex of the graph, not a jammed packing
            what = {"new-contact": "a vertex: hyperstatic by one contact",
                    "rattler-cage": "a vertex: a rattler touches its cage",
                    "force-zero": "a contact force is 0: it unjams past here"}.get(end.get("type"), "an end")
            return (f"<Packing dim={self.dim} N={self.n} gamma={self.gamma:g} phi={self.phi:.12f} "
                    f"family end {end.get('type')} ({what}; {end.get('detail')}); "
                    f"contacts={len(self.contacts)} touching (forces not unique there)>")
        return (f"<Packing dim={self.dim} N={self.n} gamma={self.gamma:g} phi={self.phi:.12f} "
                f"contacts={len(self._get('contacts', []))} certified={bool(c.get('certified', False))}>")


def _record_text(p: RecordLike) -> str:
    if isinstance(p, Packing):
        return p.to_record()
    return Packing.from_record(p).to_record()


def _finite_or_raise(obj: Any, where: str) -> Any:
    """obj unchanged; ValueError naming the field if any number in it is NaN or infinite."""
    if isinstance(obj, float) and not math.isfinite(obj):
        raise ValueError(f"{where} must be a finite number, got {obj}")
    if isinstance(obj, dict):
        for k, v in obj.items():
            _finite_or_raise(v, f"{where}.{k}" if where != "params" else str(k))
    elif isinstance(obj, (list, tuple)):
        for k, v in enumerate(obj):
            _finite_or_raise(v, f"{where}[{k}]")
    return obj


def _params(params: dict) -> str:
    return json.dumps(_finite_or_raise(_plain(params), "params"), allow_nan=False)


def _plain(v: Any) -> Any:
    """numpy scalars and arrays as Python numbers and lists (for JSON)."""
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, np.generic):
        return v.item()
    return v


def _seeds(seeds: Union[int, Iterable[int]]) -> list:
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        seeds = [seeds]
    out = []
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)):
            raise ValueError(f"seeds must be integers, got {s!r}")
        if not 0 <= int(s) < 2**63:
            raise ValueError(f"seeds must be in [0, 2^63), got {s}")
        out.append(int(s))
    return out


def _threads(threads: Optional[int]) -> int:
    if threads is None:
        return max(1, min(256, os.cpu_count() or 1))
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or not 1 <= threads <= 256:
        raise ValueError(f"threads must be an integer in [1, 256] (None: all cores), got {threads!r}")
    return int(threads)


def _number(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {v}")
    return v


def _dim(dim: Any) -> int:
    if dim not in (2, 3) or isinstance(dim, bool):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    return int(dim)


def _count(name: str, v: Any, lo: int = -2**63, hi: int = 2**63 - 1) -> int:
    """v as an int: an integer type (never a float: 1.9 is not 1) within [lo, hi]."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {v!r}")
    if not lo <= int(v) <= hi:
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {v}")
    return int(v)


def _row_id(name: str, v: Any) -> int:
    """A row id of a catalogue table (packing_id, family_id): an integer >= 1 that SQLite holds."""
    return _count(name, v, 1, 2**63 - 1)


# ----------------------------------------------------------------------------------------------
# Protocols


class JamResult(NamedTuple):
    """What a protocol run gives: the certified packings (in seed order) and the failures."""

    packings: list
    """The certified packings, one per successful seed, in seed order."""
    failures: list
    """(seed, reason) for each seed that gave no certified packing."""


def jam(n: int, gamma: float, seeds: Union[int, Iterable[int]], finish: str = "fast", dim: int = 2,
        threads: Optional[int] = None, trajectory: bool = False, **params) -> JamResult:
    """Certified jammed packings by protocol 1 (isotropic compression at fixed gamma).

    n: number of particles (even, 2..1024; half small, half large, diameter ratio 1.4).
    gamma: shear strain of the cell (finite, |gamma| <= 1e3).
    seeds: one seed or an iterable of seeds in [0, 2^63); each gives one packing or a failure,
        the same as ``jamfam jam --seed S`` for that seed.
    finish: the onset finder, "fast" (FIRE, early Newton; the CLI's default), "bisection"
        (FIRE to the 1e-16 energy window, then Newton) or "ipopt" (max phi as an NLP).
    dim: 2 (disks) or 3 (spheres).
    threads: worker threads (None: all cores); the results do not depend on it.
    trajectory: add each protocol step to the records (``jam --trace``).
    **params: any field of Protocol1Params by name (phi0, dphi0, dphi_min, v_low, v_high,
        fast_v_max, phi_max, skin, max_minimisations; nested ones as dicts: fire={...},
        newton={...}, cert={...}, contact={...}), and ipopt={...} for the Ipopt finder; see
        ``defaults("jam")``. An unknown field or a value out of its bound raises ValueError
        naming it.

    Returns JamResult(packings, failures). The records equal the CLI's byte for byte.
    """
    n = _count("n", n, 2, 1024)
    gamma = _number("gamma", gamma)
    if not isinstance(finish, str):
        raise ValueError(f"finish must be 'fast', 'bisection' or 'ipopt', got {finish!r}")
    out = _jamfam.jam(n, gamma, _seeds(seeds), finish, _dim(dim), _threads(threads), bool(trajectory),
                      _params(params))
    return _split(out)


def shear(n: int, phi: float, seeds: Union[int, Iterable[int]], pure: bool = False, dim: int = 2,
          threads: Optional[int] = None, **params) -> JamResult:
    """Protocol 2 (compression to phi at gamma = 0, then simple shear until jammed), or
    protocol 3 with pure=True (pure shear).

    phi: the target packing fraction, in (compression.phi0, 1). The other arguments as for
    :func:`jam`; **params: fields of Protocol2Params (dgamma, gamma_max, dgamma_min,
    compression={...}); see ``defaults("shear")``. Seeds that do not jam by shear are in
    ``failures`` with their status: "jammed-by-compression", "not-jammed-by-gamma-max"
    (censored), "not-jammed-before-self-image" (pure shear) or "failed: <reason>". Each record's ``protocol2`` field holds gamma_j
    and the strain steps.
    """
    n = _count("n", n, 2, 1024)
    phi = _number("phi", phi)
    out = _jamfam.shear(n, phi, _seeds(seeds), bool(pure), _dim(dim), _threads(threads), _params(params))
    return _split(out)


def _split(out) -> JamResult:
    packings, failures = [], []
    for seed, ok, text in out:
        if ok:
            packings.append(Packing(text))
        else:
            failures.append((seed, text))
    return JamResult(packings, failures)


def check(packing: RecordLike) -> dict:
    """Re-derive a record from gamma, diameters and positions alone and compare (``jamfam check``).

    Returns a dict: ok (certified and consistent with every stored field), certified,
    problems (list of str, each disagreement in words), phi and network_key (re-derived).
    """
    return _jamfam.check(_record_text(packing))


def relax(packing: RecordLike, **fire) -> Packing:
    """FIRE-minimise a configuration at its own phi and gamma (``jamfam relax``).

    **fire: FireParams fields (f_tol, max_iterations, dt_max, ...; ``defaults("relax")``). The
    result has physical pair forces (units eps/L, not normalised), certified false, and
    ``extra["relax"]`` = {status, iterations, energy_per_particle, max_force}.
    """
    return Packing(_jamfam.relax(_record_text(packing), _params(fire)))


# ----------------------------------------------------------------------------------------------
# Matrices

CSR = namedtuple("CSR", "data indices indptr shape")
CSR.__doc__ = """A sparse matrix in CSR form: data (float64), indices and indptr (int64), shape.
Returned when scipy is absent or sparse="arrays"; ``scipy.sparse.csr_matrix((data, indices,
indptr), shape)`` builds the same matrix."""


def _sparse(t, sparse: str):
    if sparse not in ("auto", "scipy", "arrays"):
        raise ValueError(f"sparse must be 'auto', 'scipy' or 'arrays', got {sparse!r}")
    m = CSR(*t)
    if sparse == "arrays":
        return m
    try:
        import scipy.sparse as sp
    except ImportError:
        if sparse == "scipy":
            raise
        return m
    return sp.csr_matrix((m.data, m.indices, m.indptr), shape=m.shape)


def _config(packing: RecordLike):
    p = packing if isinstance(packing, Packing) else Packing.from_record(packing)
    return p.positions, p.diameters, p.gamma, p.L


def energy(packing: RecordLike) -> float:
    """Total harmonic energy V = sum over overlapping pairs of (1 - r/sigma_ij)^2 / 2 (units eps)."""
    return _jamfam.energy(*_config(packing))[0]


def gradient(packing: RecordLike) -> np.ndarray:
    """dV/dx_i, shape (N, D), units eps/L (minus the force on each particle)."""
    return _jamfam.energy(*_config(packing))[1]


def hessian(packing: RecordLike, sparse: str = "auto"):
    """The Hessian d^2V / dx dx of the harmonic energy at the packing's positions, (D N, D N),
    index D i + k, units eps/L^2 (per overlapping pair: V'' n n^T + (V'/r)(I - n n^T)).

    At an exact onset every contact just touches, so this is zero up to round-off: compress
    the packing slightly and :func:`relax` it first (examples/vibrational_modes.py).
    sparse: "auto" (a scipy.sparse.csr_matrix when scipy is installed, else :class:`CSR`),
    "scipy" or "arrays".
    """
    return _sparse(_jamfam.hessian(*_config(packing)), sparse)


def contact_matrix(packing: RecordLike, sparse: str = "auto"):
    """The rigidity (contact) matrix S_c,(D i + k) = d|r_c| / dx_(i,k) of the record's backbone
    contacts, shape (Nc, D N), rows in the record's contact order (rattler columns empty).

    For a certified record, S^T f = 0 for its contact forces f (force balance) and the rank of
    S is D N' - D (N' backbone particles). sparse: as for :func:`hessian`.
    """
    return _sparse(_jamfam.contact_matrix(_record_text(packing)), sparse)


# ----------------------------------------------------------------------------------------------
# Families


class End(NamedTuple):
    """One end of a family: its type (force-zero, new-contact, rattler-cage, period,
    newton-failure, rank-loss), gamma, detail (which contact / pair / rattler) and the packing there."""

    type: str
    gamma: float
    detail: str
    packing: Optional[Packing]


class Family:
    """A geometrical family phi(gamma): one contact network continued in gamma (docs/families.md).

    Arrays along the curve, sorted by gamma, in the family's canonical frame (gamma_min in
    [0, 1), shifted by an integer from the start's gamma): gamma, phi, dphi_dgamma,
    sxy_over_p, tau_over_p, min_force (smallest contact force at P = 1), min_gap (smallest
    gap r/sigma - 1 of a non-contact pair). ends: (low, high) :class:`End`. links: the networks
    that continue at a new-contact end (dicts side, gamma, network_key, direction, is_self).
    fit: the parabola phi = phi0 - A (gamma - gamma0)^2 (dict with ok, A, gamma0, phi0, rms and
    their sigmas).
    """

    def __init__(self, d: dict):
        pts = d["points"]
        self.network_key: str = d["network_key"]
        self.points: np.ndarray = pts
        names = ("gamma", "phi", "dphi_dgamma", "sxy_over_p", "tau_over_p", "min_force", "min_gap")
        for k, name in enumerate(names):
            col = np.ascontiguousarray(pts[:, k])
            col.setflags(write=False)
            setattr(self, name, col)
        self.ends = (End(d["end_low"], d["gamma_min"], d["detail_low"], _maybe_packing(d["end_low_record"])),
                     End(d["end_high"], d["gamma_max"], d["detail_high"], _maybe_packing(d["end_high_record"])))
        self.links = [dict(side=s, gamma=g, network_key=k, direction=dr, is_self=bool(i))
                      for s, g, k, dr, i in d["links"]]
        self.window_keys = dict(d["window_keys"])
        self.fit = dict(ok=bool(d["fit_ok"]), A=d["A"], gamma0=d["gamma0"], phi0=d["phi0"], rms=d["fit_rms"],
                        sigma_A=d["sigma_A"], sigma_gamma0=d["sigma_gamma0"], sigma_phi0=d["sigma_phi0"])
        self.mirror_key: str = d["mirror_key"]
        self.params: dict = json.loads(d["params"]) if d["params"] else {}

    def __len__(self) -> int:
        return len(self.gamma)

    def __repr__(self) -> str:
        return (f"<Family gamma [{self.ends[0].gamma:.6f}, {self.ends[1].gamma:.6f}] "
                f"ends {self.ends[0].type}/{self.ends[1].type} points={len(self)}>")


def _maybe_packing(text: str) -> Optional[Packing]:
    return Packing(_jamfam.canonical(text)) if text else None


def trace(packing: RecordLike, **continuation) -> Family:
    """The family through a certified packing, both branches traced to their ends (the
    continuation ``jamfam trace`` runs on each catalogued packing; same points for the same record).

    **continuation: ContinuationParams fields (max_step, initial_step, gamma_span, event_tol,
    corrector={...}, ...; ``defaults("trace")``). The start is re-derived with the Newton and
    certificate params its record states. Raises ValueError for a record that is not a
    certified exact onset.
    """
    return Family(_jamfam.trace(_record_text(packing), _params(continuation)))


def defaults(which: str) -> dict:
    """The default params of a solver as the records state them: "jam" (Protocol1Params),
    "ipopt", "shear" (Protocol2Params), "relax" (FireParams) or "trace" (ContinuationParams)."""
    return json.loads(_jamfam.defaults(which))


# ----------------------------------------------------------------------------------------------
# Catalogues (read-only)


class Catalogue:
    """A jamfam catalogue (SQLite, docs/catalogue.md), opened read-only.

    Tables come back as numpy structured arrays (strings as object columns) or lists of dicts.
    Packing numbers are the CLI's: rank in (gamma, phi, network_key, first_seed).
    Use as a context manager or call :meth:`close`. A missing file raises FileNotFoundError, a
    file that is not a catalogue ValueError, a damaged one OSError ("malformed").
    """

    def __init__(self, path: Union[str, os.PathLike]):
        path = os.fspath(path)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"catalogue '{path}' does not exist or is not a file")
        self.path = path
        uri = "file:" + urllib.parse.quote(os.path.abspath(path))
        try:
            # check_same_thread=False: a reader used from another thread (a thread pool, a GUI)
            # is safe, SQLite serialises its connections' calls
            self._db = sqlite3.connect(uri + "?mode=ro", uri=True, check_same_thread=False)
            self._db.execute("SELECT 1 FROM sqlite_master LIMIT 1").fetchall()
        except sqlite3.DatabaseError as e:
            if "not a database" in str(e):
                raise ValueError(f"'{path}' is not a jamfam catalogue ({e})") from None
            # read-only media: SQLite cannot create the -shm of a WAL file; read it as immutable,
            # unless a -wal with committed pages lies beside it (immutable would not see them)
            wal = path + "-wal"
            if os.path.exists(wal) and os.path.getsize(wal) > 0:
                raise OSError(f"cannot read catalogue '{path}' on read-only media: its journal '{wal}' "
                              "holds pages not yet in the file (open it once where it can be written)") from None
            self._db = sqlite3.connect(uri + "?immutable=1", uri=True, check_same_thread=False)
        try:
            self.meta = dict(self._db.execute("SELECT key, value FROM meta"))
        except sqlite3.DatabaseError as e:
            if "malformed" in str(e):  # damaged, as the CLI's exit 4
                raise OSError(f"catalogue '{path}' is damaged: {e}") from None
            raise ValueError(f"'{path}' is not a jamfam catalogue ({e})") from None
        if self.meta.get("format") != "jamfam.catalogue":
            raise ValueError(f"'{path}' is not a jamfam catalogue (meta.format missing)")
        def meta_int(key: str, default: Optional[str] = None) -> int:
            v = self.meta.get(key, default)
            if v is None or not str(v).lstrip("-").isdigit():
                raise ValueError(f"catalogue '{path}': meta.{key} must be an integer, got {v!r}")
            return int(v)
        self.schema_version = meta_int("schema_version", "0")
        if not 1 <= self.schema_version <= 4:
            raise ValueError(f"catalogue '{path}' has schema version {self.schema_version}; this jamfam reads 1 to 4")
        self.dim = meta_int("dim", "2")
        if self.dim not in (2, 3):
            raise ValueError(f"catalogue '{path}': meta.dim must be 2 or 3, got {self.dim}")
        self.n = meta_int("N")
        if not (2 <= self.n <= 1024 and self.n % 2 == 0):
            raise ValueError(f"catalogue '{path}': meta.N must be even, in [2, 1024], got {self.n}")
        cols = {r[1] for r in self._db.execute("PRAGMA table_info(packings)")}
        self._hyper = "hyperstatic" in cols
        tables = {r[0] for r in self._db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        self._has_families = "families" in tables

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> "Catalogue":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _rows(self, sql: str, args: Sequence = ()):
        try:
            return self._db.execute(sql, args).fetchall()
        except sqlite3.DatabaseError as e:
            raise OSError(f"catalogue '{self.path}': {e}") from None

    def _structured(self, rows, fields) -> np.ndarray:
        return np.array([tuple(r) for r in rows], dtype=np.dtype(fields))

    _NUMBERED = ("(SELECT p.*, ROW_NUMBER() OVER (ORDER BY p.gamma, p.phi, p.network_key, p.first_seed) AS number "
                 "FROM packings p)")

    def packings(self, gamma: Optional[float] = None) -> np.ndarray:
        """The distinct packings (optionally at one gamma, exactly as catalogued), by number:
        number, packing_id, gamma, phi, network_key, tau_over_p, sxy_over_p, first_seed, hits
        (seeds that reached it), flagged, hyperstatic, n_self_stresses."""
        hyper = "p.hyperstatic, p.n_self_stresses" if self._hyper else "0, 1"
        sql = (f"SELECT p.number, p.packing_id, p.gamma, p.phi, p.network_key, p.tau_over_p, p.sxy_over_p, "
               f"p.first_seed, (SELECT COUNT(*) FROM hits h WHERE h.packing_id = p.packing_id), p.flagged, {hyper} "
               f"FROM {self._NUMBERED} p")
        args: tuple = ()
        if gamma is not None:
            sql += " WHERE p.gamma = ?"
            args = (_number("gamma", gamma),)
        sql += " ORDER BY p.number"
        return self._structured(self._rows(sql, args), [
            ("number", np.int64), ("packing_id", np.int64), ("gamma", np.float64), ("phi", np.float64),
            ("network_key", object), ("tau_over_p", np.float64), ("sxy_over_p", np.float64),
            ("first_seed", np.uint64), ("hits", np.int64), ("flagged", np.bool_), ("hyperstatic", np.bool_),
            ("n_self_stresses", np.int32)])

    def packing(self, packing_id: int) -> Packing:
        """The record of one packing (by packing_id, the stable row id the family tables use)."""
        rows = self._rows("SELECT record FROM packings WHERE packing_id = ?", (_row_id("packing_id", packing_id),))
        if not rows:
            raise ValueError(f"catalogue '{self.path}' has no packing_id {packing_id}")
        return Packing.from_record(rows[0][0])

    def gammas(self) -> np.ndarray:
        """The distinct gamma values catalogued, ascending."""
        return np.array([r[0] for r in self._rows("SELECT DISTINCT gamma FROM packings ORDER BY gamma")])

    def hits(self, gamma: Optional[float] = None) -> np.ndarray:
        """Every (gamma, seed) that reached a packing: gamma, seed, packing_id, number."""
        sql = f"SELECT h.gamma, h.seed, h.packing_id, p.number FROM hits h JOIN {self._NUMBERED} p USING (packing_id)"
        args: tuple = ()
        if gamma is not None:
            sql += " WHERE h.gamma = ?"
            args = (_number("gamma", gamma),)
        sql += " ORDER BY h.gamma, h.seed"
        return self._structured(self._rows(sql, args), [("gamma", np.float64), ("seed", np.uint64),
                                                        ("packing_id", np.int64), ("number", np.int64)])

    def failures(self) -> list:
        """Seeds that gave no certified packing: dicts gamma, seed, reason."""
        return [dict(gamma=g, seed=s, reason=r)
                for g, s, r in self._rows("SELECT gamma, seed, reason FROM failures ORDER BY gamma, seed")]

    def runs(self) -> list:
        """The runs that wrote the catalogue: dicts run_id, info (command, params, ...), started,
        ended (None if interrupted), summary."""
        out = []
        for rid, info, started, ended, summary in self._rows(
                "SELECT run_id, info, started, ended, summary FROM runs ORDER BY run_id"):
            try:
                out.append(dict(run_id=rid, info=json.loads(info), started=started, ended=ended,
                                summary=json.loads(summary) if summary else None))
            except json.JSONDecodeError as e:  # as the CLI: a run row that is not JSON is damage
                raise OSError(f"catalogue '{self.path}' is damaged: runs row {rid} is not JSON ({e})") from None
        return out

    def _need_families(self) -> None:
        if not self._has_families:
            raise ValueError(f"catalogue '{self.path}' has no family tables (run `jamfam trace` on it)")

    def families(self) -> np.ndarray:
        """The traced families (``jamfam trace`` / ``explore``): family_id, network_key,
        start_packing_id (0 if found from a vertex), gamma_min, gamma_max, phi_min, phi_max,
        end_low, end_high, fit_ok, A, gamma0, phi0, fit_rms, mirror_family_id,
        origin_family_id, origin_side."""
        self._need_families()
        rows = self._rows("SELECT family_id, network_key, start_packing_id, gamma_min, gamma_max, phi_min, phi_max, "
                          "end_low, end_high, fit_ok, A, gamma0, phi0, fit_rms, COALESCE(mirror_family_id, 0), "
                          "COALESCE(origin_family_id, 0), COALESCE(origin_side, '') FROM families ORDER BY family_id")
        rows = [tuple(math.nan if v is None else v for v in r) for r in rows]
        return self._structured(rows, [
            ("family_id", np.int64), ("network_key", object), ("start_packing_id", np.int64),
            ("gamma_min", np.float64), ("gamma_max", np.float64), ("phi_min", np.float64), ("phi_max", np.float64),
            ("end_low", object), ("end_high", object), ("fit_ok", np.bool_), ("A", np.float64),
            ("gamma0", np.float64), ("phi0", np.float64), ("fit_rms", np.float64), ("mirror_family_id", np.int64),
            ("origin_family_id", np.int64), ("origin_side", object)])

    def points(self, family_id: int) -> np.ndarray:
        """The points of one family, by gamma: gamma, phi, dphi_dgamma, sxy_over_p, tau_over_p,
        min_force, min_gap (the rows of ``families --out`` points.csv)."""
        self._need_families()
        rows = self._rows("SELECT gamma, phi, dphi_dgamma, sxy_over_p, tau_over_p, min_force, min_gap "
                          "FROM family_points WHERE family_id = ? ORDER BY k", (_row_id("family_id", family_id),))
        return self._structured(rows, [(c, np.float64) for c in
                                       ("gamma", "phi", "dphi_dgamma", "sxy_over_p", "tau_over_p", "min_force",
                                        "min_gap")])

    def links(self, family_id: Optional[int] = None) -> np.ndarray:
        """The links at new-contact ends (the graph's edges leaving each vertex): family_id, side,
        gamma, network_key, direction, is_self, continues."""
        self._need_families()
        sql = "SELECT family_id, side, gamma, network_key, direction, is_self, continues FROM family_links"
        args: tuple = ()
        if family_id is not None:
            sql += " WHERE family_id = ?"
            args = (_row_id("family_id", family_id),)
        sql += " ORDER BY family_id, side, gamma, network_key"
        return self._structured(self._rows(sql, args), [
            ("family_id", np.int64), ("side", object), ("gamma", np.float64), ("network_key", object),
            ("direction", np.int8), ("is_self", np.bool_), ("continues", np.bool_)])

    def members(self, family_id: int) -> np.ndarray:
        """packing_ids of the catalogued packings lying on a family."""
        self._need_families()
        return np.array([r[0] for r in self._rows(
            "SELECT packing_id FROM family_members WHERE family_id = ? ORDER BY packing_id",
            (_row_id("family_id", family_id),))],
            dtype=np.int64)

    def __repr__(self) -> str:
        return f"<Catalogue '{self.path}' dim={self.dim} N={self.n} schema={self.schema_version}>"
