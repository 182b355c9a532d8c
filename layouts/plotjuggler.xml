<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab containers="1" tab_name="torsional">
   <Container>
    <DockSplitter orientation="-" sizes="0.333333;0.333333;0.333333" count="3">
     <DockArea name="...">
      <plot flip_x="false" flip_y="false" style="Lines" mode="TimeSeries">
       <range bottom="0" top="1" left="0" right="1"/>
       <limitY/>
       <curve name="/drill/state/bit_rpm" color="#1f77b4"/>
       <curve name="/drill/state/top_drive_speed" color="#d62728"/>
       <curve name="/bit/rpm/data" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot flip_x="false" flip_y="false" style="Lines" mode="TimeSeries">
       <range bottom="0" top="1" left="0" right="1"/>
       <limitY/>
       <curve name="/drill/state/wob" color="#1f77b4"/>
       <curve name="/bit/wob/data" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot flip_x="false" flip_y="false" style="Lines" mode="TimeSeries">
       <range bottom="0" top="1" left="0" right="1"/>
       <limitY/>
       <curve name="/drill/state/tob" color="#1f77b4"/>
       <curve name="/drill/state/surface_torque" color="#d62728"/>
       <curve name="/bit/tob/data" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="lateral">
   <Container>
    <DockSplitter orientation="-" sizes="0.333333;0.333333;0.333333" count="3">
     <DockArea name="...">
      <plot flip_x="false" flip_y="false" style="Lines" mode="TimeSeries">
       <range bottom="0" top="1" left="0" right="1"/>
       <limitY/>
       <curve name="/lateral/state/stations[0]/radial" color="#1f77b4"/>
       <curve name="/lateral/state/stations[1]/radial" color="#d62728"/>
       <curve name="/lateral/state/stations[2]/radial" color="#2ca02c"/>
       <curve name="/lateral/state/stations[3]/radial" color="#ff7f0e"/>
       <curve name="/lateral/state/stations[4]/radial" color="#9467bd"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot flip_x="false" flip_y="false" style="Lines" mode="TimeSeries">
       <range bottom="0" top="1" left="0" right="1"/>
       <limitY/>
       <curve name="/lateral/state/stations[0]/contact_force" color="#1f77b4"/>
       <curve name="/lateral/state/stations[1]/contact_force" color="#d62728"/>
       <curve name="/lateral/state/stations[2]/contact_force" color="#2ca02c"/>
       <curve name="/lateral/state/stations[3]/contact_force" color="#ff7f0e"/>
       <curve name="/lateral/state/stations[4]/contact_force" color="#9467bd"/>
      </plot>
     </DockArea>
     <DockArea name="...">
      <plot flip_x="false" flip_y="false" style="Lines" mode="XYPlot">
       <range bottom="0" top="1" left="0" right="1"/>
       <limitY/>
       <curve name="station 0 orbit" curve_x="/lateral/state/stations[0]/z" curve_y="/lateral/state/stations[0]/y" color="#1f77b4"/>
       <curve name="station 2 orbit" curve_x="/lateral/state/stations[2]/z" curve_y="/lateral/state/stations[2]/y" color="#d62728"/>
       <curve name="station 4 orbit" curve_x="/lateral/state/stations[4]/z" curve_y="/lateral/state/stations[4]/y" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="DataLoad MCAP"/>
  <plugin ID="DataLoad ROS2 bags"/>
  <plugin ID="ROS2 Topic Subscriber">
   <use_header_stamp value="false"/>
   <discard_large_arrays value="true"/>
   <max_array_size value="100"/>
   <boolean_strings_to_number value="true"/>
   <remove_suffix_from_strings value="true"/>
   <selected_topics value="/drill/state;/lateral/state;/bit/rpm;/bit/wob;/bit/tob;/top_drive/speed;/top_drive/torque"/>
  </plugin>
 </Plugins>
 <previouslyLoaded_Datafiles/>
 <customMathEquations/>
 <snippets/>
</root>
