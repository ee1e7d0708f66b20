"""What the fault tests share: a short scenario (a 2-link line from 120 km to 60 km, about a second a run) and the
seeded damage done to a file's bytes."""

import random

SHORT_BASE = """
name = "short"
[tether]
length_km = 20.0
diameter_mm = 1.0
links = 2
[release]
altitude_km = 120.0
speed_m_s = 7600.0
flight_path_angle_deg = -1.5
[run]
end_altitude_km = 60.0
output_step_s = 5.0
"""
DAMAGES = ("flip", "cut", "repeat", "garbage")


def damage(good: bytes, kind: str, rng: random.Random) -> bytes:
    """``good`` with 1-3 bits flipped, cut anywhere, a range of up to 400 bytes repeated elsewhere, or a line of
    garbage inserted before one of its lines."""
    b = bytearray(good)
    if kind == "flip":
        for _ in range(rng.randint(1, 3)):
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
    elif kind == "cut":
        b = b[: rng.randrange(len(b))]
    elif kind == "repeat":
        at, start = rng.randrange(len(b)), rng.randrange(len(b))
        b[at:at] = b[start : start + rng.randint(1, 400)]
    else:
        at = good.rfind(b"\n", 0, rng.randrange(len(good))) + 1
        b[at:at] = b"{not json,,\n"
    return bytes(b)
