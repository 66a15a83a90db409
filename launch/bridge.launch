<launch>
  <!-- The rosbridge v2 server (ws://localhost:9090) and the web page (http://localhost:8000);
       web.launch adds the pourer. The bridge respawns when it dies: the page reconnects.
       Against a real rosbridge_suite instead: bridge:=false and start rosbridge_websocket on
       the same port (see the README). -->
  <arg name="bridge" default="true"/>
  <arg name="address" default="127.0.0.1"/>
  <arg name="port" default="9090"/>
  <arg name="page_port" default="8000"/>
  <!-- rosbridge_suite's syntax, e.g. "[/joint_states, /tams_pour/*]"; empty: the bridge's
       default, this package's interfaces only -->
  <arg name="topics_glob" default=""/>
  <arg name="services_glob" default=""/>
  <arg name="params_glob" default=""/>
  <!-- the Origin headers a WebSocket may bring (a browser sends its page's): the page's own;
       add the robot PC's name when the page is opened from another machine -->
  <arg name="allowed_origins" default="[http://localhost:$(arg page_port), http://127.0.0.1:$(arg page_port)]"/>
  <node if="$(arg bridge)" pkg="tams_pour" type="bridge" name="bridge" output="screen"
        respawn="true" respawn_delay="1">
    <param name="address" value="$(arg address)"/>
    <param name="port" value="$(arg port)"/>
    <param if="$(eval topics_glob != '')" name="topics_glob" value="$(arg topics_glob)"/>
    <param if="$(eval services_glob != '')" name="services_glob" value="$(arg services_glob)"/>
    <param if="$(eval params_glob != '')" name="params_glob" value="$(arg params_glob)"/>
    <param name="allowed_origins" value="$(arg allowed_origins)"/>
  </node>
  <node pkg="tams_pour" type="web_page" name="web_page" output="screen" required="true">
    <param name="address" value="$(arg address)"/>
    <param name="port" value="$(arg page_port)"/>
  </node>
</launch>
