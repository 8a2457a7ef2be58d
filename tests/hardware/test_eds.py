"""The shipped EDS: canopen loads it, and it holds exactly the objects the layer uses."""

import canopen

from neckid.hardware.protocol import EDS_PATH, OBJ


def test_eds_loads_with_the_used_objects_only():
    od = canopen.import_od(EDS_PATH, 5)
    pdo_objects = {0x1400, 0x1401, 0x1600, 0x1601, 0x1800, 0x1801, 0x1A00, 0x1A01}
    assert {obj.index for obj in od.values()} == set(OBJ.values()) | pdo_objects
    # Node-id relative COB-IDs of the predefined connection set.
    assert od[0x1400][1].default == 0x205 and od[0x1401][1].default == 0x305
    assert od[0x1800][1].default == 0x185 and od[0x1801][1].default == 0x285
    # What the PDOs carry must be mappable, what is set up by SDO need not be.
    for index in (0x6040, 0x6041, 0x6064, 0x606C, 0x6078, 0x607A):
        assert od[index].pdo_mappable, hex(index)
    assert od[0x1000].default == 0x00020192  # CiA 402 drive
    assert len(od[0x607D]) == 3
