# An example of a stiffer tyre, in table form: a 7.50-16 8-ply bias-ply light-truck tyre of
# about the thesis tyre's size. Its figures are illustrative (of the order such carcasses show:
# about 1.5 x the radial's vertical stiffness, a shorter footprint, less damping), not a test
# of a real tyre: fit your own with `roughtrac tyre fit`.
format: roughtrac-tyre 1
name: 7.50-16 8PR bias (example)
geometry:
  outer_radius: 0.39
  section_height: 0.19
  width: 0.2
construction: bias        # A = 15
pressure_range: [69.0e+3, 448.0e+3]    # 10-65 psi
stiffness:                # k_T [N/m], interpolated in log P
  pressure: [69.0e+3, 138.0e+3, 207.0e+3, 276.0e+3, 345.0e+3, 448.0e+3]
  value:    [128.0e+3, 205.0e+3, 285.0e+3, 365.0e+3, 445.0e+3, 560.0e+3]
  outside: refuse
contact_coefficient:      # q [m/N^0.5]
  pressure: [69.0e+3, 138.0e+3, 207.0e+3, 276.0e+3, 345.0e+3, 448.0e+3]
  value:    [3.4e-3, 2.85e-3, 2.55e-3, 2.35e-3, 2.2e-3, 2.05e-3]
  outside: refuse
damping_ratio:            # ζ
  pressure: [69.0e+3, 138.0e+3, 207.0e+3, 276.0e+3, 345.0e+3, 448.0e+3]
  value:    [0.11, 0.085, 0.072, 0.064, 0.058, 0.052]
  outside: refuse
