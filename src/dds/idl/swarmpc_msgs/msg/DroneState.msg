# A drone's full state estimate, exactly the 12 numbers of swarmpc's model (thesis (2.2)).
# On the wire: swarmpc_msgs::msg::dds_::DroneState_ (DroneState.idl beside this file).

# stamp: the control tick's time; frame_id: "world"
std_msgs/Header header
# the drone's name, e.g. "d3"
string child_frame_id
# x y z [m], world frame
float64[3] position
# vx vy vz [m/s], world frame
float64[3] velocity
# roll, pitch, yaw [rad], ZXY Euler angles: R = Rz(yaw) Rx(roll) Ry(pitch) (body -> world)
float64[3] euler_zxy
# p q r [rad/s], body frame
float64[3] body_rates
