"""CANopen bridge to the CiA 402 drives and sensors of the exoskeleton, with an emulated drive network."""
