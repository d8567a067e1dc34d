"""One simulation of the railcar on a grade, and the spectrum of its mesh force.

    python examples/single_simulation.py [--grade PERMILLE] [--speed KMH] [--duration S]

The analytical mesh stiffness is fitted to its Fourier series, the coupled vehicle-track model
runs at constant speed over the FRA-irregular track, and the front pinion's mesh force is
summarised: its mean against the static balance (grade force plus running resistance shared
by the pinions, along the line of action), and its spectral line at the mesh frequency
f_m = v / p with the support sidebands f_m +- f_r, f_r = v / L.
"""

import argparse

import rackdyn


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grade", type=float, default=100.0, metavar="PERMILLE")
    ap.add_argument("--speed", type=float, default=30.0, metavar="KMH")
    ap.add_argument("--duration", type=float, default=1.0, metavar="S")
    args = ap.parse_args(argv)
    grade, speed = args.grade * 1e-3, args.speed / 3.6  # SI: tan(theta), m/s

    case = rackdyn.default_case()
    series = rackdyn.fit_series(rackdyn.stiffness_curve(case, "analytical"), case)
    result = rackdyn.simulate(case, series, grade, speed, duration=args.duration,
                              progress=False)
    force = result.histories["mesh_force"].sel(pinion=1)  # xarray, units "N"
    print(f"{args.grade:g} permille, {args.speed:g} km/h, {args.duration:g} s simulated")
    print(f"mean mesh force {float(force.mean()) / 1e3:.3f} kN, static balance "
          f"{rackdyn.static_mesh_force(case, grade) / 1e3:.3f} kN")

    p, L = rackdyn.geometry(case).pitch, case.supports.spacing
    f_m, f_r = speed / p, speed / L
    freq, amp = result.spectrum("mesh_force", pinion=1, window="hann")
    peaks = rackdyn.find_mesh_peaks(freq, amp, f_m, f_r, n_sidebands=1, units="N")
    print(f"mesh frequency f_m = v/p = {f_m:.3f} Hz, support frequency f_r = v/L = {f_r:.3f} Hz")
    for _, row in peaks.iterrows():
        print(f"  {row['label']:<12} nominal {row['nominal_frequency_Hz']:8.3f} Hz  found "
              f"{row['found_frequency_Hz']:8.3f} Hz  amplitude {row['amplitude'] / 1e3:7.3f} kN"
              f"  {'peak' if row['found'] else 'no peak'}")


if __name__ == "__main__":
    main()
