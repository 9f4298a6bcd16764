# QoS overrides for `ros2 bag record --qos-profile-overrides-path`: the recorder keeps a
# deep reader queue, so a busy machine does not make it lose steps of the 1 kHz topics.
/collar/pose: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/collar/twist: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/joint_states: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/motor_currents: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/dead_zone: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
/clock: {history: keep_last, depth: 1000, reliability: reliable, durability: volatile}
