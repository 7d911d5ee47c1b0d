<!-- Test-only MJCF for test/test_dynamics.py: three independent serial chains in one model.
     1. finger: planar 2-link finger (hinges about z, gravity -y), welded fingertip body + site;
     2. scara: RRPR SCARA-like arm on a tilted base (so gravity acts on every joint), with
        explicit off-diagonal inertias, a rotated child frame, a joint ref, an unaligned
        wrist axis with an offset anchor, armature and damping (not the GE A4: its parameters
        are not public; lengths 0.40/0.30 m and masses 10/6/2/0.5 kg are a stand-in);
     3. box: planar payload on slide-x, slide-y, hinge-z in one body (offset hinge anchor).
     Collisions are off: only M, bias and passive forces are compared. -->
<mujoco model="mechanics_test">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 -9.81 0" timestep="0.001"/>
  <default>
    <geom contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <body name="finger_base" pos="-0.08 0 0">
      <geom type="box" size="0.01 0.01 0.01" mass="0.2"/>
      <body name="f_link1" pos="0 0 0">
        <joint name="f_j1" type="hinge" axis="0 0 1" damping="0.02" armature="0.001" range="-2 2"/>
        <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01" mass="0.05"/>
        <body name="f_link2" pos="0.1 0 0">
          <joint name="f_j2" type="hinge" axis="0 0 1" armature="0.0005"/>
          <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.008" mass="0.03"/>
          <body name="f_tip" pos="0.1 0 0">
            <geom type="sphere" size="0.01" mass="0.01" pos="0.002 0.001 0"/>
            <site name="f_tip_site" pos="0 0 0"/>
          </body>
        </body>
      </body>
    </body>

    <body name="scara_base" pos="1 0 0" quat="0.9 0.3 0.2 0.1">
      <geom type="cylinder" size="0.1 0.1" mass="20"/>
      <body name="s_link1" pos="0 0 0.2">
        <joint name="s_j1" type="hinge" axis="0 0 1" damping="0.5" armature="0.01"/>
        <inertial pos="0.2 0.01 0" quat="0.96 0 0.28 0" mass="10" diaginertia="0.1 0.2 0.25"/>
        <body name="s_link2" pos="0.4 0 0" quat="0.98 0 0 0.2">
          <joint name="s_j2" type="hinge" axis="0 0 1" ref="0.3"/>
          <inertial pos="0.15 0 0.02" mass="6" fullinertia="0.05 0.06 0.07 0.001 0.002 0.003"/>
          <body name="s_link3" pos="0.3 0 0">
            <joint name="s_j3" type="slide" axis="0 0 1" armature="0.1" damping="2" ref="0.05"/>
            <inertial pos="0 0 -0.1" mass="2" diaginertia="0.01 0.01 0.002"/>
            <body name="s_link4" pos="0 0 -0.2">
              <joint name="s_j4" type="hinge" axis="0 0.1 1" pos="0.01 0 0"/>
              <inertial pos="0.01 0.02 -0.03" mass="0.5" diaginertia="0.001 0.002 0.0015"/>
              <site name="s_tool" pos="0.02 0 -0.05"/>
            </body>
          </body>
        </body>
      </body>
    </body>

    <body name="box" pos="0 0.12 0">
      <joint name="box_x" type="slide" axis="1 0 0"/>
      <joint name="box_y" type="slide" axis="0 1 0" damping="0.1"/>
      <joint name="box_rz" type="hinge" axis="0 0 1" pos="0.005 -0.01 0"/>
      <geom type="box" size="0.03 0.03 0.03" mass="0.1"/>
      <site name="box_center" pos="0 0 0"/>
    </body>
  </worldbody>
</mujoco>
