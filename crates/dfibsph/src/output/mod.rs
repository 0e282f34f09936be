pub mod atomic;
pub mod vtk;
