//! Figures and report pages: line, log–log and map plots (plotters).

pub mod plot;
