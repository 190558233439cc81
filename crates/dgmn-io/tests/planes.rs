//! JPEG reading, per-channel planes, header sizes and folder listing.

use dgmn_io::{IoError, LUMA_WEIGHTS, image_size, list_images, read_gray, read_planes};
use image::{ImageBuffer, Luma, Rgb};

fn rgb_image(w: u32, h: u32) -> ImageBuffer<Rgb<u8>, Vec<u8>> {
    ImageBuffer::from_fn(w, h, |x, y| {
        Rgb([
            (x * 7 % 256) as u8,
            (y * 5 % 256) as u8,
            ((x + y) * 3 % 256) as u8,
        ])
    })
}

#[test]
fn jpeg_reads_as_gray_and_planes_consistently() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("photo.JPG");
    rgb_image(40, 30)
        .save_with_format(&p, image::ImageFormat::Jpeg)
        .unwrap();
    let gray = read_gray(&p).unwrap();
    let planes = read_planes(&p).unwrap();
    assert_eq!(gray.dim(), (30, 40));
    assert_eq!(planes.dim(), (3, 30, 40));
    assert_eq!(image_size(&p).unwrap(), (30, 40));
    // Gray is the luma of the planes (both from the same decoded samples).
    for r in 0..30 {
        for c in 0..40 {
            let y: f64 = (0..3)
                .map(|k| LUMA_WEIGHTS[k] * f64::from(planes[[k, r, c]]))
                .sum();
            assert!(
                (y - f64::from(gray[[r, c]])).abs() < 1e-6,
                "{y} {}",
                gray[[r, c]]
            );
        }
    }
    assert!(planes.iter().all(|v| (0.0..=1.0).contains(v)));
}

#[test]
fn gray_png_planes_equal_read_gray() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("g.png");
    let img: ImageBuffer<Luma<u16>, Vec<u16>> =
        ImageBuffer::from_fn(9, 5, |x, y| Luma([(x * 5000 + y * 300) as u16]));
    img.save(&p).unwrap();
    let planes = read_planes(&p).unwrap();
    assert_eq!(planes.dim(), (1, 5, 9));
    assert_eq!(
        planes.index_axis(ndarray::Axis(0), 0),
        read_gray(&p).unwrap()
    );
}

#[test]
fn listing_is_sorted_recursive_and_skips_others() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::create_dir_all(root.join("b/sub")).unwrap();
    std::fs::create_dir_all(root.join(".hidden")).unwrap();
    let small = rgb_image(4, 4);
    for name in [
        "z.png",
        "a.jpeg",
        "b/sub/c.tif",
        "b/d.JPG",
        ".hidden/e.png",
        ".x.png.1-2.tmp",
    ] {
        let fmt = image::ImageFormat::from_path(name.trim_end_matches(".1-2.tmp").to_lowercase())
            .unwrap_or(image::ImageFormat::Png);
        small.save_with_format(root.join(name), fmt).unwrap();
    }
    std::fs::write(root.join("notes.txt"), "not an image").unwrap();
    let list: Vec<String> = list_images(root)
        .unwrap()
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    assert_eq!(list, ["a.jpeg", "b/d.JPG", "b/sub/c.tif", "z.png"]);
    assert!(matches!(
        list_images(root.join("missing")),
        Err(IoError::NotFound { .. })
    ));
    assert!(list_images(root.join("notes.txt")).is_err());
}

#[test]
fn corrupt_headers_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("broken.png");
    std::fs::write(&p, b"\x89PNG\r\n\x1a\n garbage").unwrap();
    let e = image_size(&p).unwrap_err().to_string();
    assert!(e.contains("broken.png"), "{e}");
    let e = read_planes(&p).unwrap_err().to_string();
    assert!(e.contains("broken.png"), "{e}");
}
