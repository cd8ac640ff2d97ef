//! The `rotormix` command-line tool.
fn main() {
    println!("rotormix: see README.md");
}
