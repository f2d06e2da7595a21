"""Drive-loop spectral radius of the PUMA 560 at 0.7 rad, Ts = 10 ms, with model error.

For the perturbation table's two model-error cases, the loop whose law cancels with the nominal
model (what the simulations run) and, for contrast, the loop of a law that knows the mismatched
plant (what dfl reported for such runs before 15 Dec 2026). Quoted in docs/design.md ("With
model error")::

    python tools/mismatch_radius.py
"""

import numpy as np

import dfl
from dfl.design import analyze_drive_loop, discretize_pd, lqr_gains
from dfl.simulate import mismatched_plant

CASES = {"masses +20 %, 1 kg payload": dict(mass_scale=1.2, payload_kg=1.0),
         "km -10 %, kb +10 %, R +10 %": dict(motor_scale={"km": 0.9, "kb": 1.1, "R": 1.1})}


def main() -> None:
    nominal, gains, pose = dfl.puma560(), lqr_gains(), np.full(6, 0.7)
    for method in ("tustin", "backward"):
        c = discretize_pd(gains, 0.01, method=method)
        print(f"{method}: nominal {analyze_drive_loop(c, nominal, pose).max_pole_magnitude:.4f}")
        for name, kw in CASES.items():
            plant = mismatched_plant(nominal, **kw)
            ours = analyze_drive_loop(c, plant, pose, controller_plant=nominal).max_pole_magnitude
            knows = analyze_drive_loop(c, plant, pose).max_pole_magnitude
            print(f"  {name}: law with the nominal model {ours:.4f}; law that knows the plant {knows:.4f}")


if __name__ == "__main__":
    main()
