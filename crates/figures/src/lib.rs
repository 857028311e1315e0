//! One definition per figure and table of Schröter et al. (2006) (filled by issue 6).
#![deny(missing_docs)]
