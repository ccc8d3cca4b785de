"""A gust response on the default delta wing, the way the house style's data flow reads.

Run: python examples/gust_response.py
"""

import aeroplate
from aeroplate import gusts


def main() -> dict:
    case = aeroplate.Case.default()
    model = aeroplate.build(case)
    eq = model.static(speed=20.0, alpha0_deg=1.0)
    fl = model.flutter(alpha0_deg=[0.0], speeds="5:45:1")
    gust = gusts.Harmonic(amplitude_deg=0.75, frequency=12.0)
    res = model.simulate(speed=20.0, alpha0_deg=1.0, gust=gust, duration=3.0)
    print(f"static tip deflection {eq.tip_deflection_over_thickness:.3f} h")
    print("flutter boundaries at 0 deg: " + ", ".join(
        f"{b.kind} {b.speed:.1f} m/s {b.frequency_hz:.1f} Hz" for b in fl.scans[0].boundaries))
    print(f"gust 0.75 deg at 12 Hz: tip RMS {res.tip.rms_deflection_over_thickness:.3f} h, "
          f"dominant {res.tip.dominant_frequency_hz:.2f} Hz ({res.labels.aero})")
    return {"static": eq, "flutter": fl, "result": res}


if __name__ == "__main__":
    main()
