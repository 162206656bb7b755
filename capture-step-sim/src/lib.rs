//! capture-step-sim: the worlds the capture-step controller is tested in.
