//! Writes image | labels | shadow strips of the first samples of a dataset
//! split, for eyeballing: `preview_dataset DIR SPLIT N OUT.png`.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use doorstep_core::dataset::Split;
use doorstep_perception::data::Dataset;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let ds = Dataset::open(std::path::Path::new(&a[1])).unwrap();
    let split = match a[2].as_str() {
        "train" => Split::Train,
        "val" => Split::Val,
        _ => Split::Test,
    };
    let n: usize = a[3].parse().unwrap();
    let infos: Vec<_> = ds.infos(split).into_iter().take(n).collect();
    let (w, h) = (ds.manifest().width, ds.manifest().height);
    let mut out = image::RgbImage::new(3 * w, h * infos.len() as u32);
    for (i, info) in infos.iter().enumerate() {
        let s = ds.load_sample(info).unwrap();
        let hist = s.labels.histogram();
        println!("{} h {:.1} m: {:?}", info.image, info.height_m, hist);
        let mask = s.labels.to_rgb();
        for v in 0..h {
            for u in 0..w {
                let y = i as u32 * h + v;
                out.put_pixel(u, y, *s.image.get_pixel(u, v));
                out.put_pixel(w + u, y, *mask.get_pixel(u, v));
                let sh = s.shadow.as_ref().is_some_and(|m| m[(v * w + u) as usize]);
                let g = if sh { 255 } else { 0 };
                out.put_pixel(2 * w + u, y, image::Rgb([g, g, g]));
            }
        }
    }
    out.save(&a[4]).unwrap();
}
