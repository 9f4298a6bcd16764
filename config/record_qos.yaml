# QoS overrides for `ros2 bag record --qos-profile-overrides-path`: the recorder
# keeps a reader queue as deep as the node's, so a busy machine does not make it
# lose steps of the 1 kHz topics.  Generated from corexy_sim/ros/topics.py
# (python3 -m corexy_sim.ros.topics --record-qos); no namespace; the
# sim/ names are the node's under launch/control.launch.py.
/collar/pose: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/collar/twist: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/joint_states: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/sim/joint_states: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/motor_currents: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/dead_zone: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/clock: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
