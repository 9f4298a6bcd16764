<library path="corexy_sim_hardware">
  <class name="corexy_sim_hardware/PolledTopicSystem"
         type="corexy_sim_hardware::PolledTopicSystem"
         base_class_type="hardware_interface::SystemInterface">
    <description>
      JointState topics as a ros2_control system: read() takes the newest state message from
      its subscription without an executor (no wake-up per arrival), write() publishes the
      effort commands every cycle.
    </description>
  </class>
</library>
