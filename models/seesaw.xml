<!-- The paper's seesaw: a 1.8 m x 0.8 m board on a pivot across the walking
     direction, free to tilt about 2.5 degrees either way (the hinge's range).
     The robot starts on the board, 0.1 m before the pivot, so the board rests
     tilted down at its start end and tips as the robot walks past the pivot
     within the paper's 100-action episode (from 0.25 m before it, no
     episode of the default learner reached it; docs/MEASUREMENTS.md).
     A walk ends, without a fall, once the torso passes the `finish` site,
     0.15 m before the far end, where the front foot's toe nears the edge. -->
<mujoco model="seesaw">
  <include file="bioloid.xml"/>
  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.85 0.85 0.85" rgb2="0.7 0.7 0.7" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="30 40"/>
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="3 4 0.1" material="grid" contype="1" conaffinity="2"/>
    <geom name="pivot" type="cylinder" size="0.03 0.4" pos="0.25 0 0.03" euler="1.5708 0 0" contype="0" conaffinity="0" rgba="0.4 0.3 0.2 1"/>
    <body name="board" pos="0.25 0 0.06">
      <joint name="seesaw" type="hinge" axis="0 1 0" range="-0.0436 0.0436" damping="0.5" armature="0.01"/>
      <geom name="board" type="box" size="0.9 0.4 0.01" pos="0 0 0.01" mass="3" contype="1" conaffinity="2" rgba="0.7 0.55 0.35 1" friction="1.0 0.02 0.001"/>
      <site name="start" pos="-0.1 0 0.02" size="0.01" rgba="0 1 0 0.3"/>
      <site name="finish" pos="0.75 0 0.02" size="0.01" rgba="1 0 0 0.3"/>
    </body>
  </worldbody>
</mujoco>
