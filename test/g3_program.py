"""A line-by-line scalar transcription of the thesis's program G.3 (app. G), as a test reference.

Deliberately written as the BASIC was — one loop, plain floats, 0.1 Hz rectangle sums — and
sharing no code with roughtrac_ros, so that agreement checks the vectorised model.
"""

import math


def g3_efficiency(pressure, slip, go=4e-6, n=2.0, speed=5.0, torque=None):
    """Return (eta_n, E[DBP], sigma_DBP, E[zdot^2]) as program G.3 computes them."""
    r, m = 0.374, 200.0
    m1 = m * 9.81
    h5 = 0.17
    k = 30000 + 0.773 * pressure  # line 460
    q = (-4.61 * math.log10(pressure) + 26.82) / 1000  # line 470
    e = -0.1363 * math.log10(pressure) + 0.7884  # line 480
    l5 = 0.5 * q * math.sqrt(m1)  # line 490: half contact length
    d = r - m1 / k  # line 500: rolling radius
    u = 1 - math.exp(-7 * m1 / k / h5)  # line 510: recovery factor
    w = speed / d / (1 - slip)  # line 520
    f1 = math.sqrt(k / m) / 2 / math.pi  # line 530
    c = e * 4 * m * f1 * math.pi  # line 540
    t1 = 330 * (1 - math.exp(-30 * slip)) + 20 if torque is None else torque  # line 550
    r8 = (t1 / 8 / r**3 - u * c * w**2 / 12 / speed) * q**2  # line 670
    e8 = t1 / r + r8 * m1  # line 680
    e2, e3 = r8 * c, r8 * k  # lines 690-700
    c9 = z9 = 0.0
    for i in range(1, 201):  # lines 920-1070
        w1 = i / 10
        p1 = go * speed ** (n - 1) * w1 ** (-n)
        b1 = w1 / f1
        h1 = e3**2 + (e2 * 2 * math.pi * w1) ** 2
        h2 = (1 - b1**2) ** 2 + (2 * e * b1) ** 2
        b9 = 2 * math.pi * w1 * l5 / speed
        h3 = math.sin(b9) / b9
        h4 = b1**4 * h3**2 / h2
        c9 += 4 * math.pi**2 * h4 * w1**2 * p1
        z9 += h4 * h1 * p1
    e9 = c9 * 0.1  # line 1080
    m4 = math.sqrt(z9 * 0.1)  # lines 1090-1100
    e1 = e8 - u * e9 * c / speed  # line 720
    return (e1 - m4) * speed / t1 / w, e1, m4, e9
