# One parameter file for the whole roughtrac graph: every node takes the parameters it declares
# (same names everywhere). Use with:  roughtrac run --ros-args --params-file config/roughtrac.yaml
# or per node:  profile_publisher --ros-args --params-file config/roughtrac.yaml -r __ns:=/front_left
# Units are SI (REP 103): m, s, Pa, N, rad/s; spatial frequency in c/m.
/**:
  ros__parameters:
    # --- road (profile_publisher) ---------------------------------------------------------
    source: synthetic          # synthetic | file | range (downward ranger on `range` + `odom`)
    synthetic_mode: analytic   # analytic: the road's exact PSD; profile: a generated profile, measured
    road_class: "D"            # ISO 8608 class A..H, "smooth", or "" to use road_go / road_n
    road_go: 4.0e-6            # m^3, S = Go·Ω^-n
    road_n: 2.0
    sine_amplitude: 0.0        # m (half peak-to-peak); > 0 selects a sine road of sine_wavelength
    sine_wavelength: 0.8       # m
    seed: 0
    profile_file: ""           # CSV/NPY heights for source: file
    profile_dx: 0.0            # m; 0 = from the file's x column
    publish_rate: 10.0         # Hz, windows per second (synthetic, file)
    window_length: 20.0        # m of road per PSD window
    window_overlap: 0.75
    grid_dx: 0.005             # m, distance grid of the ranger profile
    fit_low: 0.0               # c/m, Go/n fit band; 0 = automatic
    fit_high: 0.0
    # --- operating point fallbacks (used while odom / joint_states / tyre_pressure are absent or stale)
    speed: 5.0                 # m/s
    slip: 0.2
    torque: 0.0                # N·m; 0 = the thesis's torque-slip model
    inflation_pressure: 137900.0  # Pa
    wheel_joint: wheel         # joint of joint_states: velocity [rad/s], effort [N·m]
    stale_timeout: 0.5         # s
    # --- tyre: a tyre file (config/tyres/), or the thesis's Michelin 7:00 R16 XCL when empty;
    #     each value below at 0 keeps the tyre's own (a law in the pressure), any other holds at every pressure
    tyre_file: ""              # e.g. config/tyres/bias_7.50-16_8pr.yaml
    tyre_mass: 200.0           # kg on the wheel (static load N = m g)
    tyre_radius: 0.0           # m
    tyre_section_height: 0.0   # m
    tyre_stiffness: 0.0        # N/m
    tyre_damping_ratio: 0.0
    tyre_contact_coefficient: 0.0  # m/N^0.5
    tyre_recovery_constant: 0.0    # 7 radial, 15 bias
    # --- enveloping and prediction band
    envelope: rect             # rect | exp | none
    envelope_a: 0.0            # c/m; 0 = the tyre's table (Table 7.3)
    envelope_b: 0.0
    band_low: 0.1              # Hz
    band_high: 20.0            # Hz
    band_bins: 200
    diagnostics_period: 1.0    # s
