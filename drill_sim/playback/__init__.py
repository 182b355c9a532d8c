"""Using recordings again: export to files, republish on ROS 2 (replay), re-simulate (resim)."""
