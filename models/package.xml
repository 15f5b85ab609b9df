<?xml version="1.0"?>
<package format="2">
  <name>fl_drake_models</name>
  <version>0.1.0</version>
  <description>Model files of fl_drake: KUKA LBR iiwa 7 R800 and a Pendubot, primitive geometry only.</description>
  <maintainer email="dev@fl-drake.local">fl_drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
