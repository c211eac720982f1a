<!-- A small two-finger model written for handplan's MJCF reader: nested default classes, a
     childclass, all five orientation forms, joint anchors, a reference angle, limited and
     unlimited hinges, degrees and a mixed Euler sequence, geoms of every primitive type (sizes,
     positions and orientations from classes, fromto, a geom that does not collide), and a floor
     that is not the hand's. tree::mjcf's tests read it, and the MuJoCo cross-check
     (handplan-sim's tests/mjcf_fk.rs) compares its forward kinematics and its geoms with
     MuJoCo's. -->
<mujoco model="mjcf_features">
  <compiler angle="degree" eulerseq="xYz"/>
  <default>
    <joint damping="0.1"/>
    <geom type="sphere" size="0.008" density="1000"/>
    <default class="finger">
      <joint axis="0 1 0" range="-10 100"/>
      <default class="spread">
        <joint axis="0 0 1" range="-30 30"/>
      </default>
      <default class="pad">
        <geom type="cylinder" size="0.005 0.004" pos="0.001 0 0.02" euler="90 0 30"/>
      </default>
    </default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="palm" pos="0 0 0.1" quat="0.9238795 0 0.3826834 0">
      <geom/>
      <geom name="plate" type="box" size="0.03 0.02 0.004" pos="0 0 -0.005" contype="0" conaffinity="0"/>
      <body name="a_base" pos="0.02 0.03 0.01" axisangle="1 1 0 25" childclass="finger">
        <joint name="a_spread" class="spread"/>
        <geom/>
        <body name="a_proximal" pos="0 0 0.02" euler="10 -20 35">
          <joint name="a_flex" pos="0 0 0.01"/>
          <geom/>
          <geom type="capsule" size="0.006" fromto="0 0 0 0.002 0.003 0.045"/>
          <body name="a_distal" pos="0.001 -0.002 0.045" xyaxes="0 1 0 -1 0.1 0">
            <joint name="a_tip_flex" axis="1 0 0" ref="15"/>
            <geom/>
            <geom type="box" size="0.004 0.005 0.012" pos="0 0 0.015" xyaxes="1 0.2 0 0 1 0.3"/>
            <geom class="pad"/>
            <body name="a_tip" pos="0 0 0.03" zaxis="0.2 0.3 1"/>
          </body>
        </body>
      </body>
      <body name="b_base" pos="-0.02 -0.025 0.0" quat="0.7 0.1 -0.7 0.2">
        <joint name="b_free_turn" axis="0.3 -0.4 1"/>
        <joint name="b_second" axis="1 0 0" pos="0.005 0 0" range="-45 45"/>
        <geom/>
        <geom type="ellipsoid" size="0.01 0.006 0.004" axisangle="0 1 1 40"/>
        <body name="b_tip" pos="0.01 0.01 0.05" euler="-90 45 10">
          <joint name="b_tip_flex" axis="0 -1 0" pos="0 0.002 -0.003" range="0 90"/>
          <geom class="pad" quat="0.9 0.1 0 0.4"/>
          <geom/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
