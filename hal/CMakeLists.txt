# sqgrasp_hal: the hardware abstraction layer (arm and gripper over CANopen).
# Depends on nothing in the core but plain types.
