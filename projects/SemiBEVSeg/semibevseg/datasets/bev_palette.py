"""The project's colour for each BEV class (RGB), used by the dataset METAINFO and the label browser."""
from typing import Tuple

# One colour per class in BEV_CLASSES order: map layers in muted tones, objects in saturated ones so
# that boxes stand out when drawn over the ground layers.
BEV_PALETTE: Tuple[Tuple[int, int, int], ...] = (
    (128, 128, 128),  # drivable_area
    (235, 225, 90),  # ped_crossing
    (70, 160, 90),  # walkway
    (155, 115, 205),  # carpark_area
    (30, 120, 255),  # car
    (255, 140, 0),  # truck
    (230, 40, 40),  # bus
    (165, 85, 35),  # trailer
    (255, 205, 0),  # construction_vehicle
    (255, 0, 200),  # pedestrian
    (0, 215, 215),  # motorcycle
    (140, 255, 120),  # bicycle
    (255, 110, 130),  # traffic_cone
    (205, 205, 255),  # barrier
)
