//! Figures of transient runs (issue #16 item 2): r(x, t) as an animated GIF and the history of
//! any DOF (`transient --history NODE:DOF`).

use clap::Parser;
use fem_model::cli::{Cli, run};
use follicle_model::Follicle;
use integration_tests::model_path;

#[test]
fn transient_writes_an_animated_r_xt_gif_and_dof_histories() {
    let dir = std::env::temp_dir().join(format!("follicle-anim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let model = model_path("luo2021-dynamic.ron");
    let argv = [
        "follicle",
        "transient",
        model.to_str().unwrap(),
        "--t-end",
        "1e-3",
        "--dt",
        "1e-5",
        "--history",
        "W5:Uy",
        "--history",
        "W1:Rz",
        "--out",
        dir.to_str().unwrap(),
    ];
    run::<Follicle>(Cli::try_parse_from(argv).unwrap().command).unwrap();

    // The GIF: about 40 frames of 640×400 (101 states thinned evenly: 35), the curve moving.
    let file = std::fs::File::open(dir.join("r_xt.gif")).unwrap();
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options.read_info(file).unwrap();
    assert_eq!((decoder.width(), decoder.height()), (640, 400));
    let mut frames: Vec<Vec<u8>> = Vec::new();
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        assert_eq!((frame.width, frame.height), (640, 400));
        frames.push(frame.buffer.to_vec());
    }
    assert!((20..=41).contains(&frames.len()), "{} frames", frames.len());
    assert_ne!(frames[0], frames[frames.len() - 1], "the first and last frames differ");
    // Anti-aliased: besides white and the pure line colours, many intermediate levels.
    let last = &frames[frames.len() - 1];
    let mut colours: Vec<[u8; 3]> = last.chunks(4).map(|p| [p[0], p[1], p[2]]).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 32, "{} colours", colours.len());

    // Histories: one figure per DOF, labelled with the DOF and its unit, no NaN anywhere.
    for (stem, label) in [("history_W5_Uy", "W5 Uy ("), ("history_W1_Rz", "W1 Rz (deg)")] {
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains(label), "{stem}: no label {label}");
        assert!(!svg.contains("NaN"), "{stem}");
        assert!(dir.join(format!("{stem}.png")).is_file());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
