<?xml version="1.0"?>
<robot name="ur3e">
  <link name="base_link">
  </link>
  <link name="base_link_inertia">
    <visual><origin xyz="0.0 0.0 0.045" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.064" length="0.09"/></geometry></visual>
  </link>
  <link name="shoulder_link">
    <visual><origin xyz="0.0 0.0 -0.02" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.045" length="0.12"/></geometry></visual>
    <visual><origin xyz="0.0 -0.03 0.0" rpy="1.5707963267948966 0.0 0.0"/><geometry><cylinder radius="0.045" length="0.12"/></geometry></visual>
  </link>
  <link name="upper_arm_link">
    <visual><origin xyz="0.0 0.0 0.12" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.045" length="0.11"/></geometry></visual>
    <visual><origin xyz="-0.121775 0.0 0.12" rpy="0.0 1.5707963267948966 0.0"/><geometry><cylinder radius="0.035" length="0.24355"/></geometry></visual>
    <visual><origin xyz="-0.24355 0.0 0.09" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.038" length="0.14"/></geometry></visual>
  </link>
  <link name="forearm_link">
    <visual><origin xyz="-0.1066 0.0 0.02" rpy="0.0 1.5707963267948966 0.0"/><geometry><cylinder radius="0.03" length="0.2132"/></geometry></visual>
    <visual><origin xyz="-0.2132 0.0 0.060524999999999995" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.032" length="0.14105"/></geometry></visual>
  </link>
  <link name="wrist_1_link">
    <visual><origin xyz="0.0 -0.042675 0.0" rpy="1.5707963267948966 0.0 0.0"/><geometry><cylinder radius="0.032" length="0.08535"/></geometry></visual>
  </link>
  <link name="wrist_2_link">
    <visual><origin xyz="0.0 0.04605 0.0" rpy="-1.5707963267948966 0.0 0.0"/><geometry><cylinder radius="0.032" length="0.0921"/></geometry></visual>
  </link>
  <link name="wrist_3_link">
    <visual><origin xyz="0.0 0.0 -0.01" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.032" length="0.02"/></geometry></visual>
  </link>
  <link name="flange">
  </link>
  <link name="tool0">
  </link>
  <joint name="base_link-base_link_inertia" type="fixed">
    <parent link="base_link"/><child link="base_link_inertia"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 3.141592653589793"/>
  </joint>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link_inertia"/><child link="shoulder_link"/>
    <origin xyz="0.0 0.0 0.15185" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56.0" velocity="3.141592653589793"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56.0" velocity="3.141592653589793"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="-0.24355 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="56.0" velocity="3.141592653589793"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="-0.2132 0.0 0.13105" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56.0" velocity="6.283185307179586"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0.0 -0.08535 0.0" rpy="1.5707963267948966 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56.0" velocity="6.283185307179586"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin xyz="0.0 0.0921 0.0" rpy="1.5707963267948966 3.141592653589793 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56.0" velocity="6.283185307179586"/>
  </joint>
  <joint name="wrist_3-flange" type="fixed">
    <parent link="wrist_3_link"/><child link="flange"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -1.5707963267948966 -1.5707963267948966"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/><child link="tool0"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 1.5707963267948966"/>
  </joint>
</robot>
