<?xml version="1.0"?>
<package format="2">
  <name>m2v2</name>
  <version>0.1.0</version>
  <description>M2V2 lower-body humanoid (Koolen, Pratt et al., IJRR 2012, Table A1).</description>
  <maintainer email="m2v2@example.org">m2v2 developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
