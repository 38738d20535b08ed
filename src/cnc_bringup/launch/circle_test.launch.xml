<!--
  The node graph of the paper's circle test, for a ROS 2 install with the
  launch tools (apt ROS 2 Jazzy + colcon):

    ros2 launch cnc_bringup circle_test.launch.xml out_dir:=/tmp/run1 machine:=mismatched_machine.yaml

  cnc-sim does the same as separate processes and also prints the summary,
  picks a ROS_DOMAIN_ID and never overwrites an output directory; here
  out_dir must be new (the analysis refuses an existing summary).
-->
<launch>
  <arg name="machine" default="paper_machine.yaml" description="preset in share/cnc_bringup/config (or an absolute path)"/>
  <arg name="out_dir" description="run output directory: bag/ and summary.json"/>
  <arg name="feed_mm_min" default="2000.0"/>
  <arg name="circle_diameter_mm" default="44.0"/>
  <arg name="timing_mode" default="lockstep" description="lockstep or realtime"/>
  <let name="params" value="$(find-pkg-share cnc_bringup)/config/$(var machine)"/>

  <node pkg="cnc_analysis" exec="analysis" name="analysis" output="screen">
    <param from="$(var params)"/>
    <param name="out_dir" value="$(var out_dir)"/>
  </node>
  <node pkg="cnc_axis_drive" exec="axis_drive" name="x_drive" output="screen">
    <param from="$(var params)"/>
    <param name="axis" value="x"/>
  </node>
  <node pkg="cnc_axis_drive" exec="axis_drive" name="y_drive" output="screen">
    <param from="$(var params)"/>
    <param name="axis" value="y"/>
  </node>
  <node pkg="cnc_interp" exec="interpolator" name="interpolator" output="screen">
    <param from="$(var params)"/>
    <param name="feed_mm_min" value="$(var feed_mm_min)"/>
    <param name="circle_diameter_mm" value="$(var circle_diameter_mm)"/>
    <param name="timing_mode" value="$(var timing_mode)"/>
  </node>
</launch>
