#!/usr/bin/python3
"""The vibrational spectrum of a jammed packing, and its zero modes counted (docs/python.md).

    PYTHONPATH=build/python /usr/bin/python3 examples/vibrational_modes.py --n 32 --gamma 0.1 --seed 3

A certified onset has contacts that just touch, so its harmonic Hessian vanishes; the packing
is compressed (diameters scaled by 1 + --compress) and relaxed by FIRE, and the Hessian of the
relaxed packing is diagonalised (unit masses: eigenvalues are omega^2, units eps/(m L^2)).
At positive pressure the backbone is rigid, so the zero modes are the D global translations
plus D per particle that touches nothing (a free rattler); the script checks that count
(a rattler left touching one or two neighbours after relaxation would break it, and is reported).
"""
import argparse
import sys

import numpy as np

import jamfam


def free_particles(q) -> list:
    """Particles of the relaxed packing in contact with nothing (each adds D zero modes)."""
    c = q.contacts
    touched = set(c["i"].tolist()) | set(c["j"].tolist())
    return [i for i in range(q.n) if i not in touched]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=32)
    ap.add_argument("--gamma", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--compress", type=float, default=1e-3, help="relative diameter increase before relaxing")
    ap.add_argument("-o", "--output", help="also draw the density of states into this PNG")
    a = ap.parse_args(argv)
    r = jamfam.jam(a.n, a.gamma, a.seed, dim=a.dim)
    if not r.packings:
        print(f"seed {a.seed}: {r.failures[0][1]}", file=sys.stderr)
        return 3
    p = r.packings[0]
    q = jamfam.relax(jamfam.Packing.from_arrays(p.positions, p.diameters * (1 + a.compress), p.gamma, p.L))
    H = jamfam.hessian(q, sparse="arrays")
    dense = np.zeros(H.shape)
    for row in range(H.shape[0]):
        sl = slice(H.indptr[row], H.indptr[row + 1])
        dense[row, H.indices[sl]] = H.data[sl]
    w = np.linalg.eigvalsh(dense)
    # Zero to round-off: far below the smallest nonzero mode, which scales with the pressure.
    zero = np.abs(w) < 1e-9 * np.abs(w).max()
    free = free_particles(q)
    expected = a.dim + a.dim * len(free)
    print(f"N = {p.n}, D = {a.dim}, phi_J = {p.phi:.12f}, rattlers at the onset {list(p.rattlers)}, "
          f"touching nothing after compression {free}")
    print(f"relaxed: {q.extra['relax']['status']}, E/N = {q.extra['relax']['energy_per_particle']:.3e}")
    print(f"eigenvalues: min {w.min():.3e}, max {w.max():.3e}; zero modes {zero.sum()} "
          f"(expected D + D x free particles = {expected})")
    print(f"lowest nonzero omega^2 = {w[~zero].min():.4e}")
    if a.output:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        omega = np.sqrt(np.clip(w[~zero], 0, None))
        fig, ax = plt.subplots(figsize=(5, 3.5))
        ax.hist(omega, bins=30, density=True)
        ax.set_xlabel(r"$\omega$")
        ax.set_ylabel(r"$D(\omega)$")
        ax.set_title(f"N = {p.n}, compressed by {a.compress:g}")
        fig.tight_layout()
        fig.savefig(a.output, dpi=150)
    return 0 if zero.sum() == expected else 1


if __name__ == "__main__":
    sys.exit(main())
