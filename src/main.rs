//! `granvdf`: the command line of the toolkit (DEM runs, Langevin ensembles, Fokker-Planck, fits,
//! figures); everything it does is in the library, [`granvdf::cli`] parses and prints.

fn main() {
    granvdf::cli::main();
}
