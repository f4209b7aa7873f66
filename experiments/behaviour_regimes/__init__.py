"""Knowledge maintained under the robot's real behaviour (issue 19): see :mod:`.study`."""
