std_msgs/Header header
grasp_control_msgs/Contact[] contacts
