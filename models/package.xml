<?xml version="1.0"?>
<package format="2">
  <name>quad_drake_models</name>
  <version>0.1.0</version>
  <description>Drake-ready quadruped models (generated from example-robot-data) and terrain assets for quad_drake.</description>
  <maintainer email="quad_drake@example.org">quad_drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
