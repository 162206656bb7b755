//! capture-step-fit: the paper's calibration step (Sections 6.1-6.2) as a library.
