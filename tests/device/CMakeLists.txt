# Tests of the device stage.
