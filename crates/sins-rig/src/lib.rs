//! `sins-rig`: the world around a strapdown IMU on a rotary rig.
//!
//! Turntable, IMU error model, schedules and a streaming simulator that produce the samples a
//! real IMU would, so that real and simulated data take the same path through `sins-core`.
