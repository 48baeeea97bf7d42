//! Whorl (skeleton).
pub mod blobtree;
pub mod grid;
pub mod models;
