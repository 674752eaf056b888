//! Prints the paper-20 table (docs/paper-20.md):
//! `cargo run -p doorstep-sim --example paper20_table`.

fn main() {
    print!("{}", doorstep_sim::generate::paper20_table());
}
