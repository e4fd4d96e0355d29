//! Velocity-space Fokker-Planck equation: Scharfetter-Gummel finite volumes (issue 5).
