//! Times reading and converting a model (profiling aid): `load_time MODEL.osim`.
fn main() {
    let p = std::env::args()
        .nth(1)
        .expect("usage: load_time MODEL.osim");
    for _ in 0..5 {
        let t0 = std::time::Instant::now();
        let text = std::fs::read_to_string(&p).unwrap();
        let t1 = std::time::Instant::now();
        // Bare XML tokenizing (the floor under the document reader's cost).
        let mut reader = quick_xml::Reader::from_str(&text);
        while !matches!(
            reader.read_event(),
            Ok(quick_xml::events::Event::Eof) | Err(_)
        ) {}
        let t2 = std::time::Instant::now();
        let doc = talus_osim::OsimDocument::from_str(&text, &p).unwrap();
        let t3 = std::time::Instant::now();
        let _m = talus_osim::to_model(&doc).unwrap();
        let t4 = std::time::Instant::now();
        let ms = |a: std::time::Instant, b: std::time::Instant| (b - a).as_secs_f64() * 1e3;
        println!(
            "read {:.2} ms, quick-xml events {:.2} ms, document {:.2} ms, model {:.2} ms",
            ms(t0, t1),
            ms(t1, t2),
            ms(t2, t3),
            ms(t3, t4)
        );
    }
}
