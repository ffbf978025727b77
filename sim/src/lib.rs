//! Simulation: the Kinect1 renderer and its noise model, physics and trial scoring.
