// Copyright 2026 The corexy_sim Authors
//
// Licensed under the Apache License, Version 2.0 (the "License");
// you may not use this file except in compliance with the License.
// You may obtain a copy of the License at
//
//     http://www.apache.org/licenses/LICENSE-2.0
//
// Unless required by applicable law or agreed to in writing, software
// distributed under the License is distributed on an "AS IS" BASIS,
// WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
// See the License for the specific language governing permissions and
// limitations under the License.

// JointState topics as a ros2_control system, polled from the update thread.
//
// joint_state_topic_hardware_interface/JointStateTopicSystem subscribes on the
// component's node, which the controller manager spins in its executor: every state
// message wakes that executor's threads (about 500 wake-ups a second per thread at
// 250 Hz, measured), which cost ros2_control_node about 18 % of a core on the 2-core
// machine this was measured on.  Here the subscription belongs to a node that no
// executor spins; read() takes whatever arrived since the last cycle (one rmw_take
// that finds nothing, or the messages waiting), so the arrivals wake nobody.
//
// Parameters (<hardware><param>): joint_states_topic, joint_commands_topic (names
// resolved in the controller manager's namespace).  State interfaces position,
// velocity and effort are filled by joint name; a message whose arrays do not match
// its names is skipped.  write() publishes the joints with an effort command
// interface, every cycle (the node's watchdog wants fresh commands), stamped with
// the component node's ROS time as JointStateTopicSystem does; a component without
// command interfaces publishes nothing.

#include <cctype>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "hardware_interface/system_interface.hpp"
#include "hardware_interface/types/hardware_interface_return_values.hpp"
#include "hardware_interface/types/hardware_interface_type_values.hpp"
#include "pluginlib/class_list_macros.hpp"
#include "rclcpp/rclcpp.hpp"
#include "sensor_msgs/msg/joint_state.hpp"

namespace corexy_sim_hardware
{

using CallbackReturn = rclcpp_lifecycle::node_interfaces::LifecycleNodeInterface::CallbackReturn;

class PolledTopicSystem : public hardware_interface::SystemInterface
{
public:
  CallbackReturn on_init(const hardware_interface::HardwareComponentInterfaceParams & params)
  override
  {
    if (hardware_interface::SystemInterface::on_init(params) != CallbackReturn::SUCCESS) {
      return CallbackReturn::ERROR;
    }
    const auto & info = get_hardware_info();
    const std::string states_topic = parameter(info, "joint_states_topic");
    const std::string commands_topic = parameter(info, "joint_commands_topic");
    if (states_topic.empty()) {
      RCLCPP_ERROR(get_logger(), "<param name=\"joint_states_topic\"> is missing");
      return CallbackReturn::ERROR;
    }
    for (std::size_t j = 0; j < info.joints.size(); ++j) {
      const auto & joint = info.joints[j];
      Joint state;
      for (const auto & interface : joint.state_interfaces) {
        if (interface.name == hardware_interface::HW_IF_POSITION) {
          state.position = joint.name + "/" + interface.name;
        } else if (interface.name == hardware_interface::HW_IF_VELOCITY) {
          state.velocity = joint.name + "/" + interface.name;
        } else if (interface.name == hardware_interface::HW_IF_EFFORT) {
          state.effort = joint.name + "/" + interface.name;
        } else {
          RCLCPP_ERROR(
            get_logger(), "joint '%s': state interface '%s' is not position, velocity or effort",
            joint.name.c_str(), interface.name.c_str());
          return CallbackReturn::ERROR;
        }
      }
      joints_.emplace(joint.name, std::move(state));
      for (const auto & interface : joint.command_interfaces) {
        if (interface.name != hardware_interface::HW_IF_EFFORT) {
          RCLCPP_ERROR(
            get_logger(), "joint '%s': command interface '%s' is not effort",
            joint.name.c_str(), interface.name.c_str());
          return CallbackReturn::ERROR;
        }
        command_.name.push_back(joint.name);
        efforts_.push_back(joint.name + "/" + interface.name);
      }
    }
    command_.effort.assign(efforts_.size(), 0.0);

    // A node of its own that no executor spins: nothing here runs on an arrival.  No
    // global arguments (a launch's __node:= remap would rename it to the controller
    // manager), no parameter services, no rosout: it only holds the two endpoints.
    rclcpp::NodeOptions options;
    options.use_global_arguments(false).start_parameter_services(false)
    .start_parameter_event_publisher(false).enable_rosout(false);
    if (!efforts_.empty() && commands_topic.empty()) {
      RCLCPP_ERROR(get_logger(), "<param name=\"joint_commands_topic\"> is missing");
      return CallbackReturn::ERROR;
    }
    const auto owner = get_node();
    try {   // an invalid topic name throws: refuse the component, not the process
      node_ = std::make_shared<rclcpp::Node>(
        node_name(info.name), owner ? owner->get_namespace() : "/", options);
      states_ = node_->create_subscription<sensor_msgs::msg::JointState>(
        states_topic, rclcpp::SensorDataQoS(),
        [](sensor_msgs::msg::JointState::ConstSharedPtr) {});
      if (!efforts_.empty()) {
        commands_ = node_->create_publisher<sensor_msgs::msg::JointState>(
          commands_topic, rclcpp::QoS(1));
      }
    } catch (const std::exception & e) {
      RCLCPP_ERROR(get_logger(), "%s: cannot create its topics: %s", info.name.c_str(), e.what());
      return CallbackReturn::ERROR;
    }
    RCLCPP_INFO(
      get_logger(), "%s: state polled from %s in read(), %zu effort command(s) to %s",
      info.name.c_str(), states_->get_topic_name(), efforts_.size(),
      commands_ ? commands_->get_topic_name() : "(none)");
    return CallbackReturn::SUCCESS;
  }

  hardware_interface::return_type read(const rclcpp::Time &, const rclcpp::Duration &) override
  {
    rclcpp::MessageInfo info;
    bool fresh = false;
    try {
      while (states_->take(incoming_, info)) {   // the newest wins; older ones are stale
        std::swap(incoming_, latest_);
        fresh = true;
      }
    } catch (const std::exception & e) {   // rmw failed: keep the last state, say so
      RCLCPP_ERROR_THROTTLE(
        get_logger(), *get_clock(), 5000, "taking from %s failed: %s",
        states_->get_topic_name(), e.what());
    }
    if (!fresh) {
      return hardware_interface::return_type::OK;
    }
    const auto & m = latest_;
    const std::size_t n = m.name.size();
    const bool has_p = m.position.size() == n, has_v = m.velocity.size() == n;
    const bool has_e = m.effort.size() == n;
    if ((!m.position.empty() && !has_p) || (!m.velocity.empty() && !has_v) ||
      (!m.effort.empty() && !has_e))
    {
      RCLCPP_WARN_THROTTLE(
        get_logger(), *get_clock(), 5000,
        "a JointState on %s whose arrays do not match its %zu names was skipped",
        states_->get_topic_name(), n);
      return hardware_interface::return_type::OK;
    }
    for (std::size_t i = 0; i < n; ++i) {
      const auto it = joints_.find(m.name[i]);
      if (it == joints_.end()) {
        continue;
      }
      const Joint & joint = it->second;
      if (has_p && !joint.position.empty()) {
        set_state(joint.position, m.position[i]);
      }
      if (has_v && !joint.velocity.empty()) {
        set_state(joint.velocity, m.velocity[i]);
      }
      if (has_e && !joint.effort.empty()) {
        set_state(joint.effort, m.effort[i]);
      }
    }
    return hardware_interface::return_type::OK;
  }

  hardware_interface::return_type write(const rclcpp::Time &, const rclcpp::Duration &) override
  {
    if (!commands_) {
      return hardware_interface::return_type::OK;
    }
    for (std::size_t k = 0; k < efforts_.size(); ++k) {
      command_.effort[k] = get_command<double>(efforts_[k]);
    }
    // The component node's time, as JointStateTopicSystem stamps (sim_node's latency).
    const auto owner = get_node();
    command_.header.stamp = owner ? owner->now() : node_->now();
    if (rclcpp::ok()) {
      commands_->publish(command_);
    }
    return hardware_interface::return_type::OK;
  }

private:
  struct Joint
  {
    std::string position, velocity, effort;   // interface names, empty where absent
  };

  static std::string parameter(const hardware_interface::HardwareInfo & info, const char * name)
  {
    const auto it = info.hardware_parameters.find(name);
    return it == info.hardware_parameters.end() ? std::string() : it->second;
  }

  static std::string node_name(const std::string & component)
  {
    std::string name = "corexy_polled_";
    for (const char c : component) {
      name += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
    }
    return name;
  }

  std::unordered_map<std::string, Joint> joints_;
  std::vector<std::string> efforts_;
  sensor_msgs::msg::JointState command_, incoming_, latest_;
  rclcpp::Node::SharedPtr node_;
  rclcpp::Subscription<sensor_msgs::msg::JointState>::SharedPtr states_;
  rclcpp::Publisher<sensor_msgs::msg::JointState>::SharedPtr commands_;
};

}  // namespace corexy_sim_hardware

PLUGINLIB_EXPORT_CLASS(corexy_sim_hardware::PolledTopicSystem, hardware_interface::SystemInterface)
