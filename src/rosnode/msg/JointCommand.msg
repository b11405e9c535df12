# baxter_core_msgs/JointCommand, the message Baxter's joint controller takes on
# /robot/limb/<left|right>/joint_command (RethinkRobotics/baxter_common). Debian ships no
# baxter_core_msgs, so the definition is repeated here and gencpp generates its C++ header at build
# time. The fields and constants below are the original's: they make the MD5 sum
# (19bfec8434dd568ab3c633d187c36f2e) a real robot checks when it connects; comments do not count.
int32 mode
float64[] command
string[]  names

int32 POSITION_MODE=1
int32 VELOCITY_MODE=2
int32 TORQUE_MODE=3
int32 RAW_POSITION_MODE=4
