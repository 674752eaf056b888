//! One module per subcommand.

pub mod deliver;
pub mod scene;
