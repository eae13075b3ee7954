# Tests of the simulators.
