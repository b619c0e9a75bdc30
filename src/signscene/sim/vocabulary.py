"""Destination and "you are here" names that signs of each environment type use.

The lists are written from signage seen in Singapore hospitals, malls, MRT stations, the
airport and the university campus (the paper's nine environment types). A world draws its
destinations without replacement, so within one world every name is distinct and a goal
matches exactly one sign row.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Vocabulary", "VOCABULARIES"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Vocabulary:
    """The names one environment type's signs use.

    Attributes:
        destinations: Places reached along paths on this level.
        upper: Places one level up (reached by up-escalators, up-stairs, lifts).
        lower: Places one level down (down-escalators, down-stairs).
        far: Places at the end of a travelator (long walks).
        locational: "You are here" lines: zones, levels, buildings.
        upper_prefix: Prefix some signs put before an upper-level name, e.g. ``"L2 "``.
        lower_prefix: The same for a lower level, e.g. ``"B1 "``.
    """

    destinations: tuple[str, ...]
    upper: tuple[str, ...]
    lower: tuple[str, ...]
    far: tuple[str, ...]
    locational: tuple[str, ...]
    upper_prefix: str = "L2 "
    lower_prefix: str = "B1 "


_HOSPITAL = Vocabulary(
    destinations=(
        "Pharmacy", "Discharge Pharmacy", "Radiology", "Specialist Clinic B",
        "Specialist Clinic C", "Emergency", "Main Building", "Blood Test Centre",
        "Admissions", "Day Surgery", "Physiotherapy", "Cashier", "Medical Records",
        "Outpatient Clinic", "Dental Centre", "Eye Centre", "Children's Clinic",
        "Cardiology", "X-Ray", "Information Counter", "Taxi Stand", "Car Park",
        "Main Entrance", "Kopitiam Food Court", "Toilets", "Chapel", "Wards 41-48",
        "Dialysis Centre", "Health Screening", "Patient Lounge",
    ),
    upper=(
        "Operating Theatres", "Intensive Care Unit", "Wards 51-58", "Endoscopy Centre",
        "Rehabilitation Centre", "Women's Clinic", "Cancer Centre",
    ),
    lower=(
        "Basement Car Park", "Mortuary", "Bus Stop", "MRT Station", "Staff Canteen",
        "Retail Pharmacy", "Nuclear Medicine",
    ),
    far=("Tower Block", "Kent Ridge Wing", "Medical Centre", "Link Bridge"),
    locational=(
        "Level 1", "Zone A", "Zone B", "Block 1", "Main Building", "Tower Block",
        "Level 2", "Kent Ridge Wing",
    ),
)

_MALL = Vocabulary(
    destinations=(
        "Taxi Stand", "Baby Changing", "Food Court", "Cinema", "Exit B", "Exit C",
        "Toilets", "Customer Service", "Supermarket", "Nursing Room", "Car Park",
        "Bus Stop", "Atrium", "Post Office", "ATM", "Pharmacy", "Money Changer",
        "Drop-off Point", "Prayer Room", "Information Counter", "Bookstore",
        "Department Store", "Pet Relief Area", "Lost and Found", "Water Fountain",
        "Sky Garden", "Playground", "Locker Area", "Tourist Office",
    ),
    upper=(
        "Restaurants", "Kids Zone", "Fitness Centre", "Library", "Roof Garden",
        "Sentosa Express", "Electronics", "Fashion",
    ),
    lower=(
        "MRT Station", "Basement Car Park", "Food Hall", "Bus Interchange",
        "Underpass", "Ice Rink",
    ),
    far=("North Wing", "South Wing", "Harbourfront Centre", "Link Bridge"),
    locational=(
        "Level 1", "Level 2", "Basement 1", "Zone B", "North Wing", "South Wing",
        "East Atrium",
    ),
    upper_prefix="L3 ",
    lower_prefix="B2 ",
)

_MRT = Vocabulary(
    destinations=(
        "Exit A", "Exit B", "Exit C", "Exit D", "Exit E", "Platform 1", "Platform 2",
        "Bus Interchange", "Fare Gates", "Passenger Service", "Ticket Machines",
        "Taxi Stand", "Toilets", "Lift Lobby", "Kent Ridge Road", "Lower Kent Ridge Road",
        "NUH Main Building", "Science Park", "Cycling Park", "Bicycle Parking",
        "Customer Service", "Pick-up Point", "Information Kiosk", "Shops",
    ),
    upper=(
        "Street Level", "Overhead Bridge", "Bus Stop", "Hospital Link", "Mall Entrance",
    ),
    lower=(
        "Platform A", "Platform B", "Circle Line", "Downtown Line", "East West Line",
        "North East Line", "Thomson Line",
    ),
    far=("Interchange Transfer", "Circle Line Transfer", "Underpass", "Exit F"),
    locational=(
        "Concourse", "Level B1", "Zone A", "Kent Ridge", "One-North", "Buona Vista",
    ),
    upper_prefix="L1 ",
    lower_prefix="B2 ",
)

_AIRPORT = Vocabulary(
    destinations=(
        "Lounges", "Gates B1-B10", "Gates C11-C22", "Transfer", "Baggage Claim",
        "Arrival Hall", "Departure Hall", "Immigration", "Check-in Row 5",
        "Check-in Row 7", "Taxi", "Toilets", "Prayer Room", "Smoking Room", "Pharmacy",
        "Money Changer", "Shower Facilities", "Information", "Lost and Found",
        "Duty Free", "Butterfly Garden", "Skytrain", "Rest Area", "Charging Points",
        "Transit Hotel", "Movie Theatre", "Left Baggage", "Free Singapore Tour",
    ),
    upper=(
        "Viewing Gallery", "Rooftop Pool", "Food Court L3", "Business Lounge",
        "Premium Lounge",
    ),
    lower=(
        "MRT", "Bus", "Car Park", "Limousine", "Coach Station", "Jewel Link",
    ),
    far=("Gates D30-D42", "Gates E1-E12", "Terminal 2", "Terminal 3", "Gates A1-A20"),
    locational=(
        "Terminal 1", "Terminal 2", "Departure Level", "Transit Area", "Level 2",
        "Zone F",
    ),
    upper_prefix="L3 ",
    lower_prefix="B1 ",
)

_CAMPUS = Vocabulary(
    destinations=(
        "Library", "Sports Hall", "Bus Stop", "Life Sciences Laboratory",
        "Temasek Life Sciences Laboratory", "Computing 1", "Computing 2", "University Hall",
        "Central Forum", "Yusof Ishak House", "Science Canteen", "Auditorium",
        "Faculty of Arts", "Faculty of Science", "Engineering Drive", "Lecture Theatre 27",
        "Student Services", "Medical Centre", "DSO", "Innovation 4.0", "Research Link",
        "Swimming Pool", "Museum", "Cultural Centre", "Car Park 10", "Carpark 3",
        "University Town", "Shuttle Bus", "Kent Ridge Crescent", "Clementi Road",
    ),
    upper=(
        "Seminar Rooms", "Level 3 Labs", "Terrace", "Study Area",
        "Design Studios",
    ),
    lower=(
        "Basement Car Park", "Bicycle Park", "Underpass", "Service Road", "Loading Bay",
    ),
    far=("Kent Vale", "Prince George's Park", "Science Park", "Heng Mui Keng Terrace"),
    locational=(
        "Block S16", "Block COM1", "Level 1", "Zone 4", "Kent Ridge Campus",
        "Science Faculty",
    ),
    upper_prefix="L3 ",
    lower_prefix="B1 ",
)

_OUTDOORS = Vocabulary(
    destinations=(
        "Bus Stop", "MRT Station", "Park Connector", "Playground", "Community Club",
        "Hawker Centre", "Jogging Track", "Fitness Corner", "Taxi Stand", "Car Park",
        "Library", "Sports Hall", "Visitor Centre", "Toilets", "Shelter", "Viewpoint",
        "Canopy Walk", "Pond", "Botanic Gardens", "Bicycle Parking", "Pavilion",
        "Lower Kent Ridge Road", "Kent Ridge Park", "Food Centre", "Swimming Complex",
        "Heritage Trail", "Learning Forest",
    ),
    upper=("Lookout Tower", "Hilltop", "Overhead Bridge", "Terrace", "Tree Top Walk"),
    lower=("Underpass", "River Promenade", "Waterfront", "Boardwalk", "Lower Garden"),
    far=("Southern Ridges", "Henderson Waves", "Marina Promenade", "East Coast Park"),
    locational=(
        "Kent Ridge Park", "Zone C", "Point 12", "Alexandra Park", "Trail 3",
    ),
    upper_prefix="",
    lower_prefix="",
)

VOCABULARIES: dict[str, Vocabulary] = {
    "campus": _CAMPUS,
    "hospital": _HOSPITAL,
    "mall": _MALL,
    "mrt": _MRT,
    "airport": _AIRPORT,
    "outdoors": _OUTDOORS,
}
"""Vocabulary by family; several environment types share one (``mall_a``..``mall_c``)."""
