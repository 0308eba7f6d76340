"""Contact-state codes are the schema's (0 tread, 1 flange, 2 detached, 3 climbing, 4 derailed) and are assigned
by the rules of states.py; the kernel assigns the same codes."""

import numpy as np

from tbcstudy.core.contact.states import CODES, classify, flag_attrs
from tbcstudy.data.schema import CONTACT_STATES


def test_codes_are_the_schema_codes():
    assert CODES == CONTACT_STATES
    attrs = flag_attrs()
    assert attrs["flag_values"].dtype == np.int8
    assert attrs["flag_meanings"].split() == [CONTACT_STATES[k] for k in sorted(CONTACT_STATES)]


def test_classify_rules():
    d = np.array([-0.005, 0.004, 0.004, 0.012, 0.012, 0.021, 0.019, 0.031])
    n = np.array([7e4, 8e4, 0.0, 9e4, 0.0, 5e4, 6e4, 0.0])
    assert list(classify(d, n, 0.010, 0.020)) == [0, 1, 2, 3, 3, 4, 3, 4]
    # the threshold is the scenario's: a reduced 10 mm threshold makes the second-arc wheels derailed
    assert list(classify(d, n, 0.010, 0.010)) == [0, 1, 2, 4, 4, 4, 4, 4]
    # past the flange crest the wheel is derailed whatever the threshold
    assert list(classify(d, n, 0.010, 0.050, crest_m=0.0205)) == [0, 1, 2, 3, 3, 4, 3, 4]


def test_kernel_threshold_comes_from_the_parameter_vector(profile):
    from tbcstudy.core.contact.interface import WheelKinematics
    from tbcstudy.core.contact.kernel import allocate_outputs, evaluate_contact, pack_parameters
    z2 = np.zeros((2, 2))
    q = np.array([[0.0325, 0.013, 0.0, 0.0]])           # left wheel on the tip arc, D_rw = 23.5 mm
    states = []
    for thr in (0.030, 0.020):
        out = allocate_outputs(1)
        evaluate_contact(WheelKinematics(q, np.zeros((1, 4)), z2, z2, z2, z2), 0.0,
                         pack_parameters(profile, lwrrd_threshold_m=thr), out)
        states.append(int(out.state[0]))
    assert states == [3, 4]
