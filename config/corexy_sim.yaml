# Every parameter of the corexy_sim node with its default (docs/readme/node.md).
# Physical parameters first (SI units, the article's Table 1, README: Parameters), then the
# node's own.  Travel limits: .inf / -.inf disable a limit (YAML infinities).
# Write doubles with a decimal point (1.0, not 1); integers are accepted too.
# The key /** matches the node under any namespace and name (sim.launch.py
# namespace:=xy, or a renamed node); use /xy/corexy_sim to address one node.
/**:
  ros__parameters:
    time_step: 0.001  # [s]
    collar_mass: 0.5  # [kg]
    gantry_mass: 1.0  # [kg]
    rotor_inertia: 0.001  # [kg m^2]
    pulley_inertia: 0.0005  # [kg m^2]
    pulley_radius: 0.05  # [m]
    motor_resistance: 0.9  # [ohm]
    torque_constant: 2.0  # [N m/A]
    back_emf_constant: 0.03  # [V s/rad]
    belt_tension_1: 1.0  # [N]
    belt_tension_2: 1.0  # [N]
    mu_belt_1_static: 0.4  # [1]
    mu_belt_1_kinetic: 0.2  # [1]
    mu_belt_2_static: 0.4  # [1]
    mu_belt_2_kinetic: 0.2  # [1]
    mu_rail_x_static: 0.4  # [1]
    mu_rail_x_kinetic: 0.2  # [1]
    mu_rail_y_static: 0.4  # [1]
    mu_rail_y_kinetic: 0.2  # [1]
    friction_arm: 1.0  # [m]
    gravity: 9.81  # [m/s^2]
    supply_voltage: 24.0  # [V]
    x_min: -.inf  # [m]
    x_max: .inf  # [m]
    y_min: -.inf  # [m]
    y_max: .inf  # [m]
    # -- node ------------------------------------------------------------------
    solver: zoh  # 'zoh', 'exact' or 'article'; takes effect on ~/reset
    timer_period: 0.004  # [s] stepping loop period; 4 steps of 1 ms per tick (read-only)
    real_time_factor: 1.0  # sim seconds per wall second
    max_catch_up_steps: 1000  # [steps] per tick; the excess is dropped and counted
    lockstep: false  # advance only on ~/step
    lockstep_steps: 1  # [steps] one control period: per ~/step call (and command, below)
    step_on_command: false  # in lockstep, each accepted command advances lockstep_steps
    as_fast_as_possible: false  # step as fast as the loop can (no clock, nothing dropped)
    reset_time: false  # ~/reset also sets sim time back to 0 (/clock jumps back)
    command_timeout: 0.5  # [s] watchdog; 0 disables
    publish_clock: false  # sim time on /clock
    frame_id: corexy_base  # (read-only)
    joint_commands_topic: joint_commands  # JointState commands (read-only)
    joint_states_topic: joint_states  # JointState output, 4 joints (read-only)
    hardware_states_rate: 0.0  # [Hz] the same JointState for a hardware interface; 0 disables
    hardware_states_topic: hardware_joint_states  # (read-only)
    initial_x: 0.0  # [m] on start and ~/reset
    initial_y: 0.0  # [m]
    diagnostics_period: 1.0  # [s] (read-only)
    marker_period: 0.03333333333333333  # [s] 0 disables (read-only)
    thread_priority: 0  # SCHED_FIFO priority of the node's threads, 0: normal (read-only)
    switch_interval: 0.0  # [s] Python's GIL switch interval, 0: Python's 5 ms (read-only)
    # Sensor model of the published state (read-only); all zero is an ideal sensor.
    encoder_counts: 0  # [counts/rev] motor encoders; the pose is computed from them; 0 disables
    position_noise: 0.0  # [m] std of the collar position noise
    velocity_noise: 0.0  # [m/s] std of the collar velocity noise
    current_noise: 0.0  # [A] std of the motor current noise
    noise_seed: 0  # seed of the noise generator
