//! `rmplan view`, looked at as a person would (issue 22): the HTML is rendered in headless Chromium (Debian's
//! `chromium`, installed by scripts/install.sh) and its screenshots are checked — the arm, the obstacles and an
//! RM-coloured path are drawn, each plan in its own viewport, and the time slider moves the arm and nothing else.
//! What each thing draws is found by difference: a screenshot with it hidden (`#hide=...`) against one without.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{assert_error, repo, rmplan};
use serde_json::Value;

const WIDTH: usize = 800;
const HEIGHT: usize = 600;
/// The 3-D views lie between the header and the chart (`--header` and `--chart` in src/cli/view/view.html).
const VIEWS: std::ops::Range<usize> = 40 + 2..HEIGHT - 180 - 2;
/// matplotlib's viridis, the RM colour scale (src/cli/view/scale.rs).
const VIRIDIS: [[u8; 3]; 5] = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rmplan-view-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn ok(args: &[&str]) -> String {
    let o = rmplan(args);
    assert!(o.status.success(), "rmplan {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// An RGB screenshot.
struct Shot {
    rgb: Vec<u8>,
}

impl Shot {
    fn at(&self, x: usize, y: usize) -> [u8; 3] {
        let k = 3 * (y * WIDTH + x);
        [self.rgb[k], self.rgb[k + 1], self.rgb[k + 2]]
    }

    /// Pixels of the views' area (columns `columns`) where the two screenshots differ visibly.
    fn differing(&self, other: &Shot, columns: std::ops::Range<usize>) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for y in VIEWS {
            for x in columns.clone() {
                let (a, b) = (self.at(x, y), other.at(x, y));
                if (0..3).any(|i| a[i].abs_diff(b[i]) > 40) {
                    out.push((x, y));
                }
            }
        }
        out
    }
}

/// Whether `c` is (near) a colour of the viridis scale.
fn on_scale(c: [u8; 3]) -> bool {
    (0..=64).any(|k| {
        let x = k as f64 / 64.0 * 4.0;
        let i = (x.floor() as usize).min(3);
        let w = x - i as f64;
        (0..3).all(|j| {
            let v = VIRIDIS[i][j] as f64 + w * (VIRIDIS[i + 1][j] as f64 - VIRIDIS[i][j] as f64);
            (c[j] as f64 - v).abs() <= 12.0
        })
    })
}

fn chromium() -> PathBuf {
    let found = std::env::var_os("PATH")
        .and_then(|paths| std::env::split_paths(&paths).map(|d| d.join("chromium")).find(|p| p.is_file()));
    found.unwrap_or_else(|| {
        panic!("chromium not found: the view's test renders it headless; apt-get install chromium (scripts/install.sh)")
    })
}

/// Chromium's screenshot of `html` with `hash` (software WebGL, no network, at most a minute).
fn screenshot(html: &Path, hash: &str, png: &Path) -> Shot {
    let profile = png.with_extension("profile");
    let mut child = Command::new(chromium())
        .args([
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader",
            "--hide-scrollbars",
            "--no-first-run",
            "--host-resolver-rules=MAP * ~NOTFOUND",
            &format!("--window-size={WIDTH},{HEIGHT}"),
            "--virtual-time-budget=3000",
            &format!("--user-data-dir={}", profile.display()),
            &format!("--screenshot={}", png.display()),
            &format!("file://{}#{hash}", html.display()),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start chromium");
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("chromium took over a minute for {hash}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = std::fs::remove_dir_all(&profile);
    let mut decoder = png::Decoder::new(std::fs::File::open(png).expect("chromium wrote a screenshot"));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().unwrap();
    let mut buffer = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buffer).unwrap();
    assert_eq!((info.width as usize, info.height as usize), (WIDTH, HEIGHT));
    let samples = info.color_type.samples();
    assert!(samples >= 3, "a colour screenshot");
    let rgb = buffer[..info.buffer_size()].chunks(samples).flat_map(|p| [p[0], p[1], p[2]]).collect();
    Shot { rgb }
}

#[test]
fn the_view_shows_the_arm_the_obstacles_and_the_rm_path_and_the_slider_moves_the_arm() {
    let t0 = Instant::now();
    chromium(); // before any work: without it, say what to install
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let dir = scratch("look");
    let (line, tree) = (dir.join("clik.json"), dir.join("rrt.json"));
    // Two plans: CLIK-RM with the ISO/TS 15066 chest limit (the speed ratio's chart), and a short RRT*-RM.
    ok(&common::paper_task(
        &ur5,
        &scene,
        line.to_str().unwrap(),
        &["--planner", "clik-rm", "--region", "chest", "--payload", "3"],
    ));
    ok(&common::paper_plan(&ur5, &scene, tree.to_str().unwrap(), "100", &[]));
    let html = dir.join("view.html");
    let (h, l, t) = (html.to_str().unwrap(), line.to_str().unwrap(), tree.to_str().unwrap());
    let said = ok(&["view", "--trajectory", l, "--trajectory", t, "--robot", &ur5, "--scene", &scene, "--out", h]);
    assert!(said.contains("2 plans (clik-rm, rrtstar-rm)"), "{said}");

    // One file, small, that fetches nothing: every script inline, no stylesheet or image links.
    let text = std::fs::read_to_string(&html).unwrap();
    assert!(text.len() < 3_000_000, "{} bytes", text.len());
    let tags: Vec<&str> =
        text.match_indices("<script").map(|(k, _)| &text[k..k + text[k..].find('>').unwrap()]).collect();
    assert_eq!(tags.len(), 3, "three.js, the data and the page's script: {tags:?}");
    assert!(tags.iter().all(|t| !t.contains("src")), "{tags:?}");
    for link in ["<link", "src=\"http", "href=\"http", "url(http", "import("] {
        assert!(!text.contains(link), "the view refers to {link}");
    }
    assert!(text.contains("License: Expat"), "three.js's licence is bundled");

    let duration = serde_json::from_str::<Value>(&std::fs::read_to_string(&line).unwrap()).unwrap()["duration_s"]
        .as_f64()
        .unwrap();
    assert!(duration > 0.5, "the arm has somewhere to go: {duration} s");
    // Six screenshots, two at a time (one per core).
    let hashes = ["t=0", "t=0&hide=robot", "t=0&hide=obstacles", "t=0&hide=path", "t=end", "t=end&hide=robot"];
    let shots: Vec<Shot> = hashes
        .chunks(2)
        .flat_map(|pair| {
            let handles: Vec<_> = pair
                .iter()
                .map(|hash| {
                    let (html, png) = (html.clone(), dir.join(format!("{}.png", hash.replace(['=', '&', ','], "_"))));
                    let hash = hash.to_string();
                    std::thread::spawn(move || screenshot(&html, &hash, &png))
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect::<Vec<_>>()
        })
        .collect();
    let [start, no_robot, no_obstacles, no_path, end, end_no_robot] = <[Shot; 6]>::try_from(shots).ok().unwrap();
    let (left, right, all) = (0..WIDTH / 2 - 2, WIDTH / 2 + 2..WIDTH, 0..WIDTH);

    // The views' background is where nothing is drawn: a corner of the first view.
    assert_eq!(start.at(WIDTH / 2 - 10, VIEWS.start + 60), [0xf4, 0xf5, 0xf7], "the views' background");
    // The arm is drawn in both viewports (side by side), and the obstacles.
    let arm_left = start.differing(&no_robot, left.clone()).len();
    let arm_right = start.differing(&no_robot, right.clone()).len();
    assert!(arm_left > 3000 && arm_right > 3000, "arm pixels: {arm_left} left, {arm_right} right");
    let obstacles = start.differing(&no_obstacles, all.clone()).len();
    assert!(obstacles > 10_000, "obstacle pixels: {obstacles}");
    // The tip path is drawn in the RM colours.
    let path = start.differing(&no_path, all.clone());
    let coloured = path.iter().filter(|&&(x, y)| on_scale(start.at(x, y))).count();
    assert!(path.len() > 300 && coloured * 2 > path.len(), "path pixels: {} ({coloured} on the RM scale)", path.len());
    // The slider moves the arm, in both viewports, and nothing else.
    let moved_left = start.differing(&end, left).len();
    let moved_right = start.differing(&end, right).len();
    assert!(moved_left > 2000 && moved_right > 2000, "pixels the arm left: {moved_left} left, {moved_right} right");
    assert!(no_robot.differing(&end_no_robot, all).is_empty(), "only the arm moves with the slider");
    eprintln!(
        "pixels: arm {arm_left} + {arm_right}, obstacles {obstacles}, path {} ({coloured} on the scale), moved \
         {moved_left} + {moved_right}; planned, viewed and looked at in {:.1} s",
        path.len(),
        t0.elapsed().as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_is_refused_in_one_line() {
    let (ur5, scene) = (repo("robots/ur5.urdf"), repo("robots/ur5_paper_scene.json"));
    let dir = scratch("errors");
    let plan = dir.join("p.json");
    let p = plan.to_str().unwrap();
    ok(&common::paper_task(&ur5, &scene, p, &["--planner", "clik-rm"]));
    let out = dir.join("v.html");
    let o = out.to_str().unwrap();
    let view = |trajectory: &str, extra: &[&str], needle: &str| {
        let mut args = vec!["view", "--trajectory", trajectory, "--robot", &ur5, "--out", o];
        args.extend_from_slice(extra);
        assert_error(&args, needle);
    };
    let edited = |name: &str, edit: &dyn Fn(&mut Value)| -> String {
        let mut value: Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
        edit(&mut value);
        let path = dir.join(name);
        std::fs::write(&path, value.to_string()).unwrap();
        path.to_str().unwrap().to_string()
    };
    let missing = dir.join("missing.json");
    let m = missing.to_str().unwrap();
    view(m, &[], "missing.json");
    view(p, &["--scene", m], "missing.json");
    view(&edited("joints.json", &|v| v["joint_names"][0] = "base_joint".into()), &[], "do not match the chain");
    view(&edited("empty.json", &|v| v["positions"] = Value::Array(vec![])), &[], "no positions");
    let no_times = edited("times.json", &|v| drop(v.as_object_mut().unwrap().remove("times")));
    view(&no_times, &[], "missing field `times`");
    // A plan of another chain of the same joints (here: a tip 5 cm off): its tip path would not be the drawn arm's.
    let other_tip = edited("tip.json", &|v| {
        for p in v["tip_positions"].as_array_mut().unwrap() {
            p[2] = (p[2].as_f64().unwrap() + 0.05).into();
        }
    });
    view(&other_tip, &[], "50.0 mm from the tip 'tool0' of this chain: was it planned with another --base or --tip");
    let png = dir.join("v.png");
    assert_error(&["view", "--trajectory", p, "--robot", &ur5, "--out", png.to_str().unwrap()], ".html");
    assert!(!out.exists(), "nothing written on an error");
    let _ = std::fs::remove_dir_all(&dir);
}
