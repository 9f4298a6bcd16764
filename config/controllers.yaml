# ros2_control controllers for the virtual CoreXY machine (launch/control.launch.py).
# Keys are "/**/name" so that the file works under any namespace.  The motors' effort
# command interface is the motor voltage [V]; their position state is the motor angle [rad].
/**/controller_manager:
  ros__parameters:
    update_rate: 250  # [Hz] the control period, 4 ms (the node steps at 1 kHz)

/**/joint_state_broadcaster:
  ros__parameters:
    type: joint_state_broadcaster/JointStateBroadcaster
    # All four joints (motor_1, motor_2, gantry_y, collar_x) on <namespace>/joint_states,
    # which robot_state_publisher turns into TF.

/**/effort_controller:
  ros__parameters:
    type: effort_controllers/JointGroupEffortController
    # <namespace>/effort_controller/commands: std_msgs/Float64MultiArray [v1, v2] [V]
    joints:
      - motor_1
      - motor_2

/**/joint_trajectory_controller:
  ros__parameters:
    type: joint_trajectory_controller/JointTrajectoryController
    joints:
      - motor_1
      - motor_2
    command_interfaces:
      - effort
    state_interfaces:
      - position
      - velocity
    # PID on the motor angle error e [rad] and rate error [rad/s] to a voltage [V], tuned
    # through the stack on this 2-CPU machine (bench/control_stack.py track; README,
    # ros2_control).  The drive is very stiff and fast (Kt / R = 2.2 N m/V on about
    # 0.004 kg m^2, almost no back-EMF damping) and the loop has 4-8 ms of delay; p 10 /
    # i 10 / d 0.15 and these tracked cleanly in two runs each, these with the narrower
    # dead-zone band.  The integral works the last millimetres out of the dead zone;
    # i_clamp bounds it to 3 V (about twice one motor's breakaway voltage).  u_clamp +-6 V
    # (not the 24 V supply) keeps a stall of the controller manager from kicking the collar
    # at full voltage.
    gains:
      motor_1: {p: 20.0, i: 20.0, d: 0.2, i_clamp_max: 3.0, i_clamp_min: -3.0,
                u_clamp_max: 6.0, u_clamp_min: -6.0}
      motor_2: {p: 20.0, i: 20.0, d: 0.2, i_clamp_max: 3.0, i_clamp_min: -3.0,
                u_clamp_max: 6.0, u_clamp_min: -6.0}
    allow_partial_joints_goal: false
    constraints:
      stopped_velocity_tolerance: 0.05  # [rad/s]
      goal_time: 1.0  # [s] after the trajectory's end to be within the goal tolerance
      motor_1: {trajectory: 0.0, goal: 0.05}  # [rad]; 0.05 rad is 1.25 mm of x or y per motor
      motor_2: {trajectory: 0.0, goal: 0.05}
