fn main() {
    println!("talus");
}
