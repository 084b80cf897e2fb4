# The thesis's tyre (ch. 6): Michelin 7:00 R16 XCL radial, buffed, on the single-wheel rig.
# Its laws were measured at 34.5, 137.9 and 310.3 kPa (§6.3); eqs. 6.2-6.4, Table 7.3.
# Schema: config/tyres/README.md. Pressures in Pa, lengths in m (REP 103).
format: roughtrac-tyre 1
name: Michelin 7:00 R16 XCL (thesis)
geometry:
  outer_radius: 0.374     # r_o, m (0.748 m diameter)
  section_height: 0.17    # H, m
  width: 0.114            # m
construction: radial      # recovery constant A = 7 in xi = 1 - exp(-A D/H) (eq. 4.10)
pressure_range: [34.5e+3, 310.3e+3]
stiffness: {a: 30000.0, b: 0.773}            # k_T = a + b·P [N/m] (eq. 6.2)
contact_coefficient: {c: -4.61e-3, d: 26.82e-3}   # q = c·log10(P) + d [m/N^0.5] (eq. 6.3)
damping_ratio: {e: -0.1363, f: 0.7884}       # ζ = e·log10(P) + f (eq. 6.4)
envelope:                 # exponential envelope 1/(1 + (Ω/a)^b), Table 7.3
  pressure: [34.5e+3, 310.3e+3]
  a: [2.7, 6.8]           # c/m
  b: [1.8, 1.6]
