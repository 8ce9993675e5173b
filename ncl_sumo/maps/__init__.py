"""Lanelet2 maps: reading (lanelet_map), conversion to SUMO nets (net_import), an example map (example),
the recorded demand (recorded), and validation against a recording (validate)."""
