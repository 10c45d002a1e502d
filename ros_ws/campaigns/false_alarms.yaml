# False alarms of the failure detector in fault-free flight (bases/fault_free_flight.yaml):
# 90 s flights through 29 drawn waypoints in a 6 x 6 x 3 m box at the fastest legs the limits
# allow (2 m/s, 3 m/s^2), the paper's case-B sensor noise, a steady wind of up to 2 m/s per
# horizontal axis with gusts of up to 1 m/s RMS through the air friction, and a vehicle whose
# mass (+-10 %) and inertia (+-20 %) differ from the flight software's model. Nothing fails:
# every detector decision is a false alarm (the summary's false_alarms, flight_hours).
# 420 samples of 90 s: 10.5 h of flight.
name: false_alarms
description: fault-free fastest legs, case-B noise, wind and gusts, mass and inertia mismatch
base: bases/fault_free_flight.yaml
seed: 18
samples: 420
set:
  # about the rotor drag of a 1 kg quadrotor (order of magnitude), per base_link axis
  physics.air_drag_coefficients_n_s_m: [0.3, 0.3, 0.1]
  wind: {velocity_mps: [0.0, 0.0, 0.0], gust_std_mps: [0.0, 0.0, 0.0],
         gust_time_constant_s: 1.0}
vary:
  mismatch.mass_factor: {uniform: [0.9, 1.1]}
  mismatch.inertia_factor: {uniform: [0.8, 1.2]}
  wind.velocity_mps[0]: {uniform: [-2.0, 2.0]}
  wind.velocity_mps[1]: {uniform: [-2.0, 2.0]}
  wind.gust_std_mps[0], wind.gust_std_mps[1]: {uniform: [0.0, 1.0]}
  wind.gust_std_mps[2]: {uniform: [0.0, 0.3]}
  seed: {integers: [0, 2147483647]}
  # the mission: waypoint i = (x, y, z) [m, odom]
  mission.waypoints_m[1][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[1][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[1][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[2][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[2][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[2][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[3][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[3][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[3][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[4][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[4][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[4][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[5][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[5][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[5][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[6][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[6][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[6][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[7][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[7][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[7][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[8][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[8][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[8][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[9][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[9][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[9][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[10][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[10][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[10][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[11][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[11][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[11][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[12][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[12][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[12][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[13][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[13][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[13][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[14][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[14][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[14][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[15][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[15][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[15][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[16][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[16][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[16][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[17][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[17][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[17][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[18][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[18][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[18][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[19][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[19][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[19][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[20][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[20][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[20][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[21][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[21][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[21][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[22][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[22][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[22][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[23][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[23][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[23][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[24][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[24][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[24][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[25][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[25][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[25][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[26][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[26][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[26][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[27][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[27][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[27][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[28][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[28][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[28][2]: {uniform: [1.0, 4.0]}
  mission.waypoints_m[29][0]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[29][1]: {uniform: [-3.0, 3.0]}
  mission.waypoints_m[29][2]: {uniform: [1.0, 4.0]}
