# Asctech Pelican as simulated by Lippiello, Ruggiero, Serra (2014), "Emergency landing for a
# quadrotor in case of a propeller failure: a backstepping approach", Sec. IV-A (there taken
# from a real Pelican, ref. [30]). Read by birotor_sim.vehicle.load_vehicle_params.
# Body frame base_link (FLU); motor layout and spin directions in docs/conventions.md.
# Floats are written with a '.' so that every YAML parser (and ROS 2) reads them as doubles.
/**:
  ros__parameters:
    vehicle:
      mass_kg: 1.2  # kg, m; paper Sec. IV-A
      inertia_kg_m2: [3.4e-3, 3.4e-3, 4.7e-3]  # kg m^2, diag(I_x, I_y, I_z); paper Sec. IV-A
      arm_length_m: 0.21  # m, l: rotor axis to centre of mass; paper Sec. IV-A
      thrust_coefficient: 1.8e-5  # N s^2/rad^2, rho_u in (3a); paper Sec. IV-A
      drag_torque_coefficient: 8.0e-7  # N m s^2/rad^2, c in (3d); paper Sec. IV-A
      rotor_inertia_kg_m2: 3.4e-5  # kg m^2, I_p in g_a of (1b); paper Sec. IV-A (printed 'kgm')
      max_rotor_speed_rad_s: 630.0  # rad/s (about 6000 rpm), actuator saturation; Sec. IV-A
      friction_coefficients: [0.0, 0.0, 7.0e-2]  # N m s, diag F_o in (1b); paper Sec. IV-A,
      # chosen there so that the birotor spins at about 7 rad/s in hover
      gravity_mps2: 9.81  # m/s^2, g; paper Sec. II
