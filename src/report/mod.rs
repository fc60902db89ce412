//! Figures and report pages: line, log–log and map plots (plotters), Markdown to HTML.

pub mod html;
pub mod plot;
