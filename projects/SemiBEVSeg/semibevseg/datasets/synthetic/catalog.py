"""What the synthetic world is made of: nuScenes categories, box sizes, attributes and the colour palette.

Colours are RGB. Every box category and ground layer has its own colour with a distinct chromaticity
(shading only scales brightness), so a pixel's colour tells which surface it shows; walkway and car-park
colours stay far from the greys that road paint blends into road asphalt.
"""
from typing import Dict, Optional, Tuple

from nuscenes.eval.detection.utils import category_to_detection_name

Colour = Tuple[int, int, int]

# The four nuScenes map names; NuScenesMap refuses any other location.
LOCATIONS: Tuple[str,
                 ...] = ('boston-seaport', 'singapore-onenorth', 'singapore-hollandvillage', 'singapore-queenstown')

# (name, description) of every nuScenes v1.0 category, in the devkit's lidarseg index order.
CATEGORIES: Tuple[Tuple[str, str], ...] = (
    ('animal', 'All animals, e.g. cats, rats, dogs, deer, birds.'),
    ('human.pedestrian.adult', 'Adult subcategory.'),
    ('human.pedestrian.child', 'Child subcategory.'),
    ('human.pedestrian.construction_worker', 'Construction worker'),
    ('human.pedestrian.personal_mobility', 'A small electric or self-propelled vehicle.'),
    ('human.pedestrian.police_officer', 'Police officer.'),
    ('human.pedestrian.stroller', 'Strollers.'),
    ('human.pedestrian.wheelchair', 'Wheelchairs.'),
    ('movable_object.barrier', 'Temporary road barrier placed in the scene in order to redirect traffic.'),
    ('movable_object.debris', 'Movable object that is left on the driveable surface.'),
    ('movable_object.pushable_pullable', 'Objects that a pedestrian may push or pull.'),
    ('movable_object.trafficcone', 'All types of traffic cone.'),
    ('static_object.bicycle_rack', 'Area or device intended to park or secure the bicycles in a row.'),
    ('vehicle.bicycle', 'Human or electric powered 2-wheeled vehicle designed to travel at lower speeds.'),
    ('vehicle.bus.bendy', 'Bendy bus subcategory.'),
    ('vehicle.bus.rigid', 'Rigid bus subcategory.'),
    ('vehicle.car', 'Vehicle designed primarily for personal use, e.g. sedans, hatch-backs, wagons, vans.'),
    ('vehicle.construction', 'Vehicles primarily designed for construction.'),
    ('vehicle.emergency.ambulance', 'All types of ambulances.'),
    ('vehicle.emergency.police', 'All types of police vehicles.'),
    ('vehicle.motorcycle', 'Gasoline or electric powered 2-wheeled vehicle designed to move rapidly.'),
    ('vehicle.trailer', 'Any vehicle trailer, both for trucks, cars and motorcycles.'),
    ('vehicle.truck', 'Vehicles primarily designed to haul cargo including pick-ups, lorries, trucks.'),
)

ATTRIBUTES: Tuple[Tuple[str, str], ...] = (
    ('vehicle.moving', 'Vehicle is moving.'),
    ('vehicle.stopped', 'Vehicle, with a driver/rider in/on it, is currently stationary but has an intent '
     'to move.'),
    ('vehicle.parked', 'Vehicle is stationary (usually for longer duration) with no immediate intent to move.'),
    ('cycle.with_rider', 'There is a rider on the bicycle or motorcycle.'),
    ('cycle.without_rider', 'There is NO rider on the bicycle or motorcycle.'),
    ('pedestrian.sitting_lying_down', 'The human is sitting or lying down.'),
    ('pedestrian.standing', 'The human is standing.'),
    ('pedestrian.moving', 'The human is moving.'),
)

# nuScenes visibility bins: token, level, description.
VISIBILITIES: Tuple[Tuple[str, str, str], ...] = (
    ('1', 'v0-40', 'visibility of whole object is between 0 and 40%'),
    ('2', 'v40-60', 'visibility of whole object is between 40 and 60%'),
    ('3', 'v60-80', 'visibility of whole object is between 60 and 80%'),
    ('4', 'v80-100', 'visibility of whole object is between 80 and 100%'),
)

# Mean box size (width, length, height) in metres, close to the nuScenes class means.
BOX_SIZES: Dict[str, Tuple[float, float, float]] = {
    'vehicle.car': (1.95, 4.6, 1.72),
    'vehicle.truck': (2.5, 6.9, 2.85),
    'vehicle.bus.rigid': (2.95, 11.2, 3.45),
    'vehicle.trailer': (2.9, 12.0, 3.8),
    'vehicle.construction': (2.8, 6.4, 3.2),
    'human.pedestrian.adult': (0.67, 0.73, 1.77),
    'human.pedestrian.child': (0.5, 0.5, 1.25),
    'vehicle.motorcycle': (0.8, 2.1, 1.45),
    'vehicle.bicycle': (0.6, 1.75, 1.3),
    'movable_object.trafficcone': (0.41, 0.41, 1.07),
    'movable_object.barrier': (2.5, 0.5, 0.98),
    'animal': (0.4, 0.8, 0.55),
    'vehicle.emergency.police': (2.0, 5.0, 1.8),
    'movable_object.debris': (1.0, 1.2, 0.35),
    'movable_object.pushable_pullable': (0.6, 0.7, 1.0),
}

# Box colour per detection class; categories the devkit does not map have their own colours.
DETECTION_CLASS_COLOURS: Dict[str, Colour] = {
    'car': (210, 30, 30),
    'truck': (245, 135, 10),
    'bus': (235, 220, 20),
    'trailer': (125, 70, 20),
    'construction_vehicle': (15, 150, 125),
    'pedestrian': (30, 60, 230),
    'motorcycle': (200, 20, 200),
    'bicycle': (20, 205, 240),
    'traffic_cone': (250, 100, 160),
    'barrier': (150, 90, 240),
}
UNMAPPED_CATEGORY_COLOURS: Dict[str, Colour] = {
    'animal': (95, 190, 160),
    'vehicle.emergency.police': (235, 235, 245),
    'movable_object.debris': (150, 150, 60),
    'movable_object.pushable_pullable': (190, 170, 150),
}

# Ground layers of the rendered world, in raster index order (see ground.py).
GROUND_LAYERS: Tuple[str, ...] = ('background', 'walkway', 'road', 'carpark', 'crossing_stripe', 'lane_marking')
GROUND_COLOURS: Dict[str, Colour] = {
    'background': (92, 112, 64),
    'walkway': (190, 150, 112),
    'road': (62, 62, 68),
    'carpark': (112, 78, 140),
    'crossing_stripe': (232, 232, 226),
    'lane_marking': (226, 222, 205),
}
# Lidar intensity per ground layer (road paint reflects more than asphalt).
GROUND_INTENSITIES: Dict[str, float] = {
    'background': 4.0,
    'walkway': 18.0,
    'road': 9.0,
    'carpark': 11.0,
    'crossing_stripe': 70.0,
    'lane_marking': 65.0,
}
SKY_ZENITH: Colour = (96, 146, 214)
SKY_HORIZON: Colour = (188, 208, 228)
HAZE: Colour = (172, 184, 194)


def box_colour(category_name: str) -> Colour:
    """RGB colour of a box of the given nuScenes category.

    Raises:
        KeyError: if the category has no colour in this palette.
    """
    detection_name: Optional[str] = category_to_detection_name(category_name)
    if detection_name is not None:
        return DETECTION_CLASS_COLOURS[detection_name]
    if category_name not in UNMAPPED_CATEGORY_COLOURS:
        raise KeyError(f'synthetic world has no colour for category {category_name!r}')
    return UNMAPPED_CATEGORY_COLOURS[category_name]
