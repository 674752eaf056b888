//! One module per subcommand.

pub mod bench;
pub mod deliver;
pub mod scene;
