<?xml version='1.0' encoding='UTF-8'?>
<!--
  PlotJuggler layout of a vtol_tracking bag (or live topics): the paper's Figs. 2-5, thrust and
  torque, and the x-y trajectory of Fig. 6, one tab each. Curve names are <topic>/<field> as
  PlotJuggler's ROS 2 parser names them, for a bag recorded without a namespace.
    plotjuggler -d bags/sample/sample.mcap -l config/plotjuggler/vtol_tracking.xml
  In the MCAP dialog tick "Use the timestamp in the message": the Lua series below combine
  topics at the same header stamp (PlotJuggler takes each extra source's nearest sample).
  Checked against the topic table by test/ros/test_layouts.py.
-->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab containers="1" tab_name="Fig. 2 position error">
   <Container>
    <DockSplitter orientation="-" count="2" sizes="0.500000;0.500000">
     <DockArea name="e = p - p_d (m)">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <limitY />
       <curve name="/controller/position_error/vector/x" color="#1f77b4" />
       <curve name="/controller/position_error/vector/y" color="#d62728" />
       <curve name="/controller/position_error/vector/z" color="#1ac938" />
      </plot>
     </DockArea>
     <DockArea name="|e| (m)">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <limitY />
       <curve name="|e|" color="#1f77b4" />
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="Fig. 3 velocity error">
   <Container>
    <DockSplitter orientation="-" count="2" sizes="0.500000;0.500000">
     <DockArea name="v~ = v - v_d (m/s), v from ground_truth/odom">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <limitY />
       <curve name="v~1" color="#1f77b4" />
       <curve name="v~2" color="#d62728" />
       <curve name="v~3" color="#1ac938" />
      </plot>
     </DockArea>
     <DockArea name="|v~| (m/s)">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <limitY />
       <curve name="|v~|" color="#1f77b4" />
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="Fig. 4 attitude error">
   <Container>
    <DockSplitter orientation="-" count="2" sizes="0.500000;0.500000">
     <DockArea name="q~ = vec(Q_d^-1 Q)">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <limitY />
       <curve name="q~1" color="#1f77b4" />
       <curve name="q~2" color="#d62728" />
       <curve name="q~3" color="#1ac938" />
      </plot>
     </DockArea>
     <DockArea name="Q_d (controller/attitude_setpoint) and Q (pose)">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <limitY />
       <curve name="/controller/attitude_setpoint/quaternion/x" color="#1f77b4" />
       <curve name="/controller/attitude_setpoint/quaternion/y" color="#d62728" />
       <curve name="/controller/attitude_setpoint/quaternion/z" color="#1ac938" />
       <curve name="/controller/attitude_setpoint/quaternion/w" color="#ff7f0e" />
       <curve name="/pose/pose/orientation/x" color="#f14cc1" />
       <curve name="/pose/pose/orientation/y" color="#9467bd" />
       <curve name="/pose/pose/orientation/z" color="#17becf" />
       <curve name="/pose/pose/orientation/w" color="#bcbd22" />
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="Fig. 5 angular velocity">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.333333;0.333333;0.333333">
     <DockArea name="omega_1 and omega_d1 (rad/s, body FLU)">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <limitY />
       <curve name="/imu/angular_velocity/x" color="#1f77b4" />
       <curve name="/controller/angular_velocity_setpoint/vector/x" color="#d62728" />
      </plot>
     </DockArea>
     <DockArea name="omega_2 and omega_d2 (rad/s, body FLU)">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <limitY />
       <curve name="/imu/angular_velocity/y" color="#1f77b4" />
       <curve name="/controller/angular_velocity_setpoint/vector/y" color="#d62728" />
      </plot>
     </DockArea>
     <DockArea name="omega_3 and omega_d3 (rad/s, body FLU)">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <limitY />
       <curve name="/imu/angular_velocity/z" color="#1f77b4" />
       <curve name="/controller/angular_velocity_setpoint/vector/z" color="#d62728" />
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="Thrust and torque">
   <Container>
    <DockSplitter orientation="-" count="2" sizes="0.500000;0.500000">
     <DockArea name="T (N)">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <limitY />
       <curve name="/cmd/wrench/wrench/force/z" color="#1f77b4" />
      </plot>
     </DockArea>
     <DockArea name="tau (N m, body FLU)">
      <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <limitY />
       <curve name="/cmd/wrench/wrench/torque/x" color="#1f77b4" />
       <curve name="/cmd/wrench/wrench/torque/y" color="#d62728" />
       <curve name="/cmd/wrench/wrench/torque/z" color="#1ac938" />
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="Fig. 6 trajectory (x-y)">
   <Container>
    <DockSplitter orientation="-" count="1" sizes="1.000000">
     <DockArea name="x-y: vehicle (pose) and reference (reference/pose)">
      <plot style="Lines" mode="XYPlot" flip_x="false" flip_y="false">
       <limitY />
       <curve name="pose x-y" curve_x="/pose/pose/position/x" curve_y="/pose/pose/position/y" color="#1f77b4" />
       <curve name="reference x-y" curve_x="/reference/pose/pose/position/x" curve_y="/reference/pose/pose/position/y" color="#d62728" />
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0" />
 </tabbed_widget>
 <use_relative_time_offset enabled="0" />
 <!-- the paper's error signals, computed from the recorded topics (Lua) -->
 <customMathEquations>
  <snippet name="|e|" language="lua">
   <global />
   <function>return math.sqrt(value * value + v1 * v1 + v2 * v2)</function>
   <linked_source>/controller/position_error/vector/x</linked_source>
   <additional_sources>
    <v1>/controller/position_error/vector/y</v1>
    <v2>/controller/position_error/vector/z</v2>
   </additional_sources>
  </snippet>
  <snippet name="v~1" language="lua">
   <global>-- R(q) v for a unit quaternion (x, y, z, w): v + w t + q x t, t = 2 q x v
function rotate(qx, qy, qz, qw, x, y, z)
  local tx = 2 * (qy * z - qz * y)
  local ty = 2 * (qz * x - qx * z)
  local tz = 2 * (qx * y - qy * x)
  return x + qw * tx + (qy * tz - qz * ty), y + qw * ty + (qz * tx - qx * tz), z + qw * tz + (qx * ty - qy * tx)
end</global>
   <function>local wx, wy, wz = rotate(v3, v4, v5, v6, value, v1, v2)
return wx - v7</function>
   <linked_source>/ground_truth/odom/twist/twist/linear/x</linked_source>
   <additional_sources>
    <v1>/ground_truth/odom/twist/twist/linear/y</v1>
    <v2>/ground_truth/odom/twist/twist/linear/z</v2>
    <v3>/ground_truth/odom/pose/pose/orientation/x</v3>
    <v4>/ground_truth/odom/pose/pose/orientation/y</v4>
    <v5>/ground_truth/odom/pose/pose/orientation/z</v5>
    <v6>/ground_truth/odom/pose/pose/orientation/w</v6>
    <v7>/reference/twist/twist/linear/x</v7>
    <v8>/reference/twist/twist/linear/y</v8>
    <v9>/reference/twist/twist/linear/z</v9>
   </additional_sources>
  </snippet>
  <snippet name="v~2" language="lua">
   <global>-- R(q) v for a unit quaternion (x, y, z, w): v + w t + q x t, t = 2 q x v
function rotate(qx, qy, qz, qw, x, y, z)
  local tx = 2 * (qy * z - qz * y)
  local ty = 2 * (qz * x - qx * z)
  local tz = 2 * (qx * y - qy * x)
  return x + qw * tx + (qy * tz - qz * ty), y + qw * ty + (qz * tx - qx * tz), z + qw * tz + (qx * ty - qy * tx)
end</global>
   <function>local wx, wy, wz = rotate(v3, v4, v5, v6, value, v1, v2)
return wy - v8</function>
   <linked_source>/ground_truth/odom/twist/twist/linear/x</linked_source>
   <additional_sources>
    <v1>/ground_truth/odom/twist/twist/linear/y</v1>
    <v2>/ground_truth/odom/twist/twist/linear/z</v2>
    <v3>/ground_truth/odom/pose/pose/orientation/x</v3>
    <v4>/ground_truth/odom/pose/pose/orientation/y</v4>
    <v5>/ground_truth/odom/pose/pose/orientation/z</v5>
    <v6>/ground_truth/odom/pose/pose/orientation/w</v6>
    <v7>/reference/twist/twist/linear/x</v7>
    <v8>/reference/twist/twist/linear/y</v8>
    <v9>/reference/twist/twist/linear/z</v9>
   </additional_sources>
  </snippet>
  <snippet name="v~3" language="lua">
   <global>-- R(q) v for a unit quaternion (x, y, z, w): v + w t + q x t, t = 2 q x v
function rotate(qx, qy, qz, qw, x, y, z)
  local tx = 2 * (qy * z - qz * y)
  local ty = 2 * (qz * x - qx * z)
  local tz = 2 * (qx * y - qy * x)
  return x + qw * tx + (qy * tz - qz * ty), y + qw * ty + (qz * tx - qx * tz), z + qw * tz + (qx * ty - qy * tx)
end</global>
   <function>local wx, wy, wz = rotate(v3, v4, v5, v6, value, v1, v2)
return wz - v9</function>
   <linked_source>/ground_truth/odom/twist/twist/linear/x</linked_source>
   <additional_sources>
    <v1>/ground_truth/odom/twist/twist/linear/y</v1>
    <v2>/ground_truth/odom/twist/twist/linear/z</v2>
    <v3>/ground_truth/odom/pose/pose/orientation/x</v3>
    <v4>/ground_truth/odom/pose/pose/orientation/y</v4>
    <v5>/ground_truth/odom/pose/pose/orientation/z</v5>
    <v6>/ground_truth/odom/pose/pose/orientation/w</v6>
    <v7>/reference/twist/twist/linear/x</v7>
    <v8>/reference/twist/twist/linear/y</v8>
    <v9>/reference/twist/twist/linear/z</v9>
   </additional_sources>
  </snippet>
  <snippet name="|v~|" language="lua">
   <global>-- R(q) v for a unit quaternion (x, y, z, w): v + w t + q x t, t = 2 q x v
function rotate(qx, qy, qz, qw, x, y, z)
  local tx = 2 * (qy * z - qz * y)
  local ty = 2 * (qz * x - qx * z)
  local tz = 2 * (qx * y - qy * x)
  return x + qw * tx + (qy * tz - qz * ty), y + qw * ty + (qz * tx - qx * tz), z + qw * tz + (qx * ty - qy * tx)
end</global>
   <function>local wx, wy, wz = rotate(v3, v4, v5, v6, value, v1, v2)
local ex, ey, ez = wx - v7, wy - v8, wz - v9
return math.sqrt(ex * ex + ey * ey + ez * ez)</function>
   <linked_source>/ground_truth/odom/twist/twist/linear/x</linked_source>
   <additional_sources>
    <v1>/ground_truth/odom/twist/twist/linear/y</v1>
    <v2>/ground_truth/odom/twist/twist/linear/z</v2>
    <v3>/ground_truth/odom/pose/pose/orientation/x</v3>
    <v4>/ground_truth/odom/pose/pose/orientation/y</v4>
    <v5>/ground_truth/odom/pose/pose/orientation/z</v5>
    <v6>/ground_truth/odom/pose/pose/orientation/w</v6>
    <v7>/reference/twist/twist/linear/x</v7>
    <v8>/reference/twist/twist/linear/y</v8>
    <v9>/reference/twist/twist/linear/z</v9>
   </additional_sources>
  </snippet>
  <snippet name="q~1" language="lua">
   <global>-- Q~ = Q_d^-1 (x) Q (Hamilton product, (x, y, z, w)), the paper's (11), taken with w~ &gt;= 0
function qerr(ax, ay, az, aw, bx, by, bz, bw)
  ax, ay, az = -ax, -ay, -az
  local x = aw * bx + bw * ax + ay * bz - az * by
  local y = aw * by + bw * ay + az * bx - ax * bz
  local z = aw * bz + bw * az + ax * by - ay * bx
  local w = aw * bw - ax * bx - ay * by - az * bz
  if w &lt; 0 then return -x, -y, -z, -w end
  return x, y, z, w
end</global>
   <function>local x, y, z, w = qerr(value, v1, v2, v3, v4, v5, v6, v7)
return x</function>
   <linked_source>/controller/attitude_setpoint/quaternion/x</linked_source>
   <additional_sources>
    <v1>/controller/attitude_setpoint/quaternion/y</v1>
    <v2>/controller/attitude_setpoint/quaternion/z</v2>
    <v3>/controller/attitude_setpoint/quaternion/w</v3>
    <v4>/pose/pose/orientation/x</v4>
    <v5>/pose/pose/orientation/y</v5>
    <v6>/pose/pose/orientation/z</v6>
    <v7>/pose/pose/orientation/w</v7>
   </additional_sources>
  </snippet>
  <snippet name="q~2" language="lua">
   <global>-- Q~ = Q_d^-1 (x) Q (Hamilton product, (x, y, z, w)), the paper's (11), taken with w~ &gt;= 0
function qerr(ax, ay, az, aw, bx, by, bz, bw)
  ax, ay, az = -ax, -ay, -az
  local x = aw * bx + bw * ax + ay * bz - az * by
  local y = aw * by + bw * ay + az * bx - ax * bz
  local z = aw * bz + bw * az + ax * by - ay * bx
  local w = aw * bw - ax * bx - ay * by - az * bz
  if w &lt; 0 then return -x, -y, -z, -w end
  return x, y, z, w
end</global>
   <function>local x, y, z, w = qerr(value, v1, v2, v3, v4, v5, v6, v7)
return y</function>
   <linked_source>/controller/attitude_setpoint/quaternion/x</linked_source>
   <additional_sources>
    <v1>/controller/attitude_setpoint/quaternion/y</v1>
    <v2>/controller/attitude_setpoint/quaternion/z</v2>
    <v3>/controller/attitude_setpoint/quaternion/w</v3>
    <v4>/pose/pose/orientation/x</v4>
    <v5>/pose/pose/orientation/y</v5>
    <v6>/pose/pose/orientation/z</v6>
    <v7>/pose/pose/orientation/w</v7>
   </additional_sources>
  </snippet>
  <snippet name="q~3" language="lua">
   <global>-- Q~ = Q_d^-1 (x) Q (Hamilton product, (x, y, z, w)), the paper's (11), taken with w~ &gt;= 0
function qerr(ax, ay, az, aw, bx, by, bz, bw)
  ax, ay, az = -ax, -ay, -az
  local x = aw * bx + bw * ax + ay * bz - az * by
  local y = aw * by + bw * ay + az * bx - ax * bz
  local z = aw * bz + bw * az + ax * by - ay * bx
  local w = aw * bw - ax * bx - ay * by - az * bz
  if w &lt; 0 then return -x, -y, -z, -w end
  return x, y, z, w
end</global>
   <function>local x, y, z, w = qerr(value, v1, v2, v3, v4, v5, v6, v7)
return z</function>
   <linked_source>/controller/attitude_setpoint/quaternion/x</linked_source>
   <additional_sources>
    <v1>/controller/attitude_setpoint/quaternion/y</v1>
    <v2>/controller/attitude_setpoint/quaternion/z</v2>
    <v3>/controller/attitude_setpoint/quaternion/w</v3>
    <v4>/pose/pose/orientation/x</v4>
    <v5>/pose/pose/orientation/y</v5>
    <v6>/pose/pose/orientation/z</v6>
    <v7>/pose/pose/orientation/w</v7>
   </additional_sources>
  </snippet>
  <snippet name="|q~|" language="lua">
   <global>-- Q~ = Q_d^-1 (x) Q (Hamilton product, (x, y, z, w)), the paper's (11), taken with w~ &gt;= 0
function qerr(ax, ay, az, aw, bx, by, bz, bw)
  ax, ay, az = -ax, -ay, -az
  local x = aw * bx + bw * ax + ay * bz - az * by
  local y = aw * by + bw * ay + az * bx - ax * bz
  local z = aw * bz + bw * az + ax * by - ay * bx
  local w = aw * bw - ax * bx - ay * by - az * bz
  if w &lt; 0 then return -x, -y, -z, -w end
  return x, y, z, w
end</global>
   <function>local x, y, z, w = qerr(value, v1, v2, v3, v4, v5, v6, v7)
return math.sqrt(x * x + y * y + z * z)</function>
   <linked_source>/controller/attitude_setpoint/quaternion/x</linked_source>
   <additional_sources>
    <v1>/controller/attitude_setpoint/quaternion/y</v1>
    <v2>/controller/attitude_setpoint/quaternion/z</v2>
    <v3>/controller/attitude_setpoint/quaternion/w</v3>
    <v4>/pose/pose/orientation/x</v4>
    <v5>/pose/pose/orientation/y</v5>
    <v6>/pose/pose/orientation/z</v6>
    <v7>/pose/pose/orientation/w</v7>
   </additional_sources>
  </snippet>
 </customMathEquations>
 <snippets />
</root>
