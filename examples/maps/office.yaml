# A ROS map_server map (drawn by make_office_map.py): qann world import examples/maps/office.yaml --out office.json --tasks 5
image: office.pgm
resolution: 0.05
origin: [-2.5, -1.5, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
