//! `dsr`: the SegICP-DSR command line.

fn main() {
    println!("dsr");
}
