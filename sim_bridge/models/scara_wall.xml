<!--
  SCARA stand-in for the GE-A4 of Murray (1990), Section 3.6 (Figs. 3.1-3.2): a hybrid
  stiffness/position law (eq. 3.21) presses a tool against a misaligned rigid surface while
  an x sinusoid is commanded, so contact breaks and re-forms.

  The real GE-A4 link lengths and masses are NOT public (none found in any public source);
  this is a stand-in: a1 = 0.40 m, a2 = 0.30 m, masses 10 / 6 / 2 / 0.5 kg (link 1, link 2,
  quill, wrist roll).  Frame: REP-103, z up, gravity -z.

  Kinematics: j1 (hinge z) at (0, 0, 0.5); j2 (hinge z) a1 further along link 1's x;
  quill (slide, +z is UP, so a positive quill displacement raises the tool) a2 further along
  link 2's x; roll (hinge z) at the quill's lower end; tool-tip site and sphere (r = 0.01 m)
  0.03 m below the roll joint.  With all joints 0 the tool-tip centre is at (0.7, 0, 0.22).
  Every body has an explicit <inertial>; no damping, armature, frictionloss or limits
  (N = gravity only: (0, 0, 2.5 kg * 9.81, 0) in joint space).

  Wall: a rigid box whose contact face has world normal n = (-sin 3deg, cos 3deg, 0), i.e. the
  wall runs along x but is rotated 3 deg from the thesis' "surface aligned with the y axis"
  (the force direction), so moving the tool along x at constant commanded y makes the wall
  recede or approach by tan 3deg * dx (about 5 mm over +-0.1 m) and contact breaks and
  re-forms.  The face passes through (0.44921, 0.16498, 0.22).

  Contact model choice: the tool-wall contact is FRICTIONLESS (condim = 1 on both geoms).
  With friction a stiffness-controlled tool sliding along a wall chatters in MuJoCo (contact
  held only 3-41 % of the time, normal-force spikes of 40-480 N, any integrator or cone);
  with condim = 1 contact is held 95-100 % of the time and the force matches K_s * offset
  (sim-dynamics-bags-facts.md).  The thesis' experiment is a grinding-type surface where the
  controller only regulates the normal stiffness, so friction is not part of the model.
  solref/solimp are set on both geoms (mixed by solmix); time constant 5 ms > 2 dt.
  Only tool_geom and wall_geom collide (contype/conaffinity 2/1 and 1/2; links 0/0).
  The custom text "wall" names the wall geom so that a run can remove it mid-run (its
  collisions disabled: the sim_bridge parameter wall_release_time, the runner's release_time).

  Keyframe "home": tool-tip centre at (0.45, 0.15, 0.22), elbow bent (q2 = 96 deg), the
  tool sphere surface 5 mm from the wall along n.  Planar 2R IK:
  cos q2 = (|p|^2 - a1^2 - a2^2) / (2 a1 a2), q1 = atan2(py, px) - atan2(a2 sin q2, a1 + a2 cos q2).
-->
<mujoco model="scara_wall">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast" cone="elliptic"/>

  <custom>
    <text name="groups" data="arm:j1,j2,quill,roll"/>
    <text name="contacts" data="wall:tool_geom,wall_geom"/>
    <text name="tool" data="tool_tip"/>
    <text name="wall" data="wall_geom"/>
  </custom>

  <default>
    <joint type="hinge" axis="0 0 1" damping="0" armature="0" frictionloss="0" limited="false"/>
    <geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/>
    <default class="wall_contact">
      <geom condim="1" friction="0 0 0" solref="0.005 1" solimp="0.95 0.99 0.001" solmix="1"/>
    </default>
  </default>

  <worldbody>
    <light pos="0.3 0 1.5" dir="0 0 -1"/>
    <camera name="top" pos="0.45 0.1 1.4" xyaxes="1 0 0 0 1 0"/>
    <geom name="wall_geom" class="wall_contact" type="box" size="0.3 0.01 0.1"
          pos="0.4486916 0.17496574 0.22" euler="0 0 0.0523598776"
          contype="1" conaffinity="2" rgba="0.5 0.5 0.5 0.6"/>

    <body name="base" pos="0 0 0">
      <inertial pos="0 0 0.25" mass="20" diaginertia="0.5 0.5 0.1"/>
      <geom type="cylinder" fromto="0 0 0 0 0 0.45" size="0.06" rgba="0.3 0.3 0.3 1"/>

      <body name="link1" pos="0 0 0.5">
        <joint name="j1"/>
        <inertial pos="0.2 0 0" mass="10" diaginertia="0.0125 0.13333 0.13333"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.05"/>
        <body name="link2" pos="0.4 0 0">
          <joint name="j2"/>
          <inertial pos="0.15 0 0" mass="6" diaginertia="0.0048 0.045 0.045"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.04"/>
          <body name="quill" pos="0.3 0 0">
            <joint name="quill" type="slide" axis="0 0 1"/>
            <inertial pos="0 0 -0.1" mass="2" diaginertia="0.0152 0.0152 0.0004"/>
            <geom type="cylinder" fromto="0 0 0.05 0 0 -0.25" size="0.02"/>
            <body name="roll" pos="0 0 -0.25">
              <joint name="roll"/>
              <inertial pos="0 0 -0.015" mass="0.5" diaginertia="1.5e-4 1.5e-4 2.25e-4"/>
              <geom type="cylinder" fromto="0 0 0 0 0 -0.02" size="0.03"/>
              <site name="tool_tip" pos="0 0 -0.03" size="0.003"/>
              <geom name="tool_geom" class="wall_contact" type="sphere" size="0.01" pos="0 0 -0.03"
                    contype="2" conaffinity="1" rgba="0.9 0.4 0.3 1"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="j1_motor" joint="j1" gear="1"/>
    <motor name="j2_motor" joint="j2" gear="1"/>
    <motor name="quill_motor" joint="quill" gear="1"/>
    <motor name="roll_motor" joint="roll" gear="1"/>
  </actuator>

  <keyframe>
    <!-- qpos order: j1 j2 quill roll -->
    <key name="home" qpos="-0.358534800 1.675152299 0 0"/>
  </keyframe>
</mujoco>
