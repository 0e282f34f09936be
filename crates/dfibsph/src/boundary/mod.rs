//! Boundaries: dynamic wall particles are ordinary particles of kind `Wall` (set up in
//! `setup`); this module holds the damping layers in front of the end walls.

pub mod damping;
