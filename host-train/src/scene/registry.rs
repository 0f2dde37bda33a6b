//! The paper's environments (Table I) and where their files are in the data directory.
//!
//! | scene | paper | role | trajectories | map |
//! |---|---|---|---|---|
//! | eth | ETH | held out for evaluation | `eth/seq_eth/obsmat.txt` | `map.png` + `H.txt` |
//! | hotel | Hotel | training | `eth/seq_hotel/obsmat.txt` | `map.png` + `H.txt` |
//! | zara01, zara02, zara03 | Zara01-03 | training | `ucy/zaraNN/crowds_zaraNN.vsp` | `crowds_zara.txt` primitives |
//! | students001 | UCY01 | training | `ucy/students001/students001.vsp` (splines of ≥ 3 control points) | none (bounds only) |
//! | students003 | UCY03 | training | `ucy/students003/students003.vsp` | its line obstacles |
//! | uni_examples, arxiepiskopi | - | extra, not in the paper's set | `ucy/...` | none |
//!
//! MC, the paper's motion-capture environment (Kretzschmar et al. 2016), is not public and is not available;
//! training uses the six public training scenes.
//!
//! Splines with fewer than 3 control points are dropped everywhere: two students001 splines have 2, and
//! dropping them gives the paper's 413 (a straight 2-point segment is no recorded walk).

use super::{companion_eligible, Scene, SceneKind};
use crate::data::maps::{self, Homography, Primitives};
use crate::data::{ewap, ucy, DataError};
use crate::world::grid::OccupancyGrid;
use crate::world::ObstacleMap;
use rpl_core::{Params, Point};
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Evaluation,
    Training,
    Extra,
}

#[derive(Clone, Copy, Debug)]
enum Source {
    Ewap {
        dir: &'static str,
        frame_seconds: f64,
    },
    Vsp {
        file: &'static str,
        units: ucy::Units,
        map: VspMap,
    },
}

#[derive(Clone, Copy, Debug)]
enum VspMap {
    None,
    Primitives(&'static str),
    OwnLines,
}

/// A registered scene.
#[derive(Clone, Copy, Debug)]
pub struct SceneDef {
    pub name: &'static str,
    pub paper_name: &'static str,
    pub role: Role,
    source: Source,
}

const ZARA_MAP: VspMap = VspMap::Primitives("substitutes/pedro-mgb_environment/environment/crowds_zara.txt");

pub const SCENES: &[SceneDef] = &[
    SceneDef {
        name: "eth",
        paper_name: "ETH",
        role: Role::Evaluation,
        source: Source::Ewap {
            dir: "eth/seq_eth",
            frame_seconds: ewap::ETH_FRAME_SECONDS,
        },
    },
    SceneDef {
        name: "hotel",
        paper_name: "Hotel",
        role: Role::Training,
        source: Source::Ewap {
            dir: "eth/seq_hotel",
            frame_seconds: ewap::HOTEL_FRAME_SECONDS,
        },
    },
    SceneDef {
        name: "zara01",
        paper_name: "Zara01",
        role: Role::Training,
        source: Source::Vsp {
            file: "ucy/zara01/crowds_zara01.vsp",
            units: ucy::Units::Pixels,
            map: ZARA_MAP,
        },
    },
    SceneDef {
        name: "zara02",
        paper_name: "Zara02",
        role: Role::Training,
        source: Source::Vsp {
            file: "ucy/zara02/crowds_zara02.vsp",
            units: ucy::Units::Pixels,
            map: ZARA_MAP,
        },
    },
    SceneDef {
        name: "zara03",
        paper_name: "Zara03",
        role: Role::Training,
        source: Source::Vsp {
            file: "ucy/zara03/crowds_zara03.vsp",
            units: ucy::Units::Pixels,
            map: ZARA_MAP,
        },
    },
    SceneDef {
        name: "students001",
        paper_name: "UCY01",
        role: Role::Training,
        source: Source::Vsp {
            file: "ucy/students001/students001.vsp",
            units: ucy::Units::Pixels,
            map: VspMap::None,
        },
    },
    SceneDef {
        name: "students003",
        paper_name: "UCY03",
        role: Role::Training,
        source: Source::Vsp {
            file: "ucy/students003/students003.vsp",
            units: ucy::Units::Pixels,
            map: VspMap::OwnLines,
        },
    },
    SceneDef {
        name: "uni_examples",
        paper_name: "-",
        role: Role::Extra,
        source: Source::Vsp {
            file: "ucy/uni_examples/uni_examples.vsp",
            units: ucy::Units::Pixels,
            map: VspMap::None,
        },
    },
    SceneDef {
        name: "arxiepiskopi",
        paper_name: "-",
        role: Role::Extra,
        source: Source::Vsp {
            file: "ucy/arxiepiskopi/arxiepiskopi1.vsp",
            units: ucy::Units::Metres,
            map: VspMap::None,
        },
    },
];

/// The minimum number of control points of a UCY spline that is loaded.
pub const MIN_CONTROL_POINTS: usize = 3;

/// The scene called `name`: the embedded `corridor`, or a recorded scene from the data directory `data`.
pub fn load_scene(name: &str, params: &Params, data: Option<&Path>) -> Result<Scene, String> {
    if name == "corridor" {
        return Ok(super::corridor::scene(params));
    }
    if name == "mc" {
        return Err("the paper's MC scene (motion capture, Kretzschmar et al. 2016) is not public".into());
    }
    let def = find(name).ok_or_else(|| {
        let names: Vec<&str> = SCENES.iter().map(|s| s.name).collect();
        format!("unknown scene '{name}' (available: corridor, {})", names.join(", "))
    })?;
    let data = data.ok_or_else(|| format!("scene '{name}' needs the data directory: --data DIR or RPL_DATA_DIR"))?;
    def.load(data, params).map(|(s, _)| s).map_err(|e| e.to_string())
}

/// The scenes called `names`, in order ([`load_scene`] each; the first that cannot be loaded is the error).
pub fn load_scenes(names: &[String], params: &Params, data: Option<&Path>) -> Result<Vec<Scene>, String> {
    names.iter().map(|n| load_scene(n, params, data)).collect()
}

pub fn find(name: &str) -> Option<&'static SceneDef> {
    SCENES.iter().find(|s| s.name == name)
}

/// The training scenes of the paper that are public.
pub fn training_scenes() -> impl Iterator<Item = &'static SceneDef> {
    SCENES.iter().filter(|s| s.role == Role::Training)
}

/// The training scenes' names (the default `--scenes` of training and imitation).
pub fn training_scene_names() -> Vec<String> {
    training_scenes().map(|s| s.name.to_owned()).collect()
}

/// Facts about a loaded scene's files beyond its tracks.
#[derive(Clone, Debug, Default)]
pub struct LoadReport {
    /// Distinct ids (EWAP) or splines (UCY) in the file.
    pub people_in_file: usize,
}

impl SceneDef {
    /// Loads the scene's trajectories and map from `data`.
    pub fn load(&self, data: &Path, params: &Params) -> Result<(Scene, LoadReport), DataError> {
        let dt = crate::data::clock_step(params.dt);
        let res = OccupancyGrid::DEFAULT_RESOLUTION;
        let (tracks, groups, people, grid) = match self.source {
            Source::Ewap { dir, frame_seconds } => {
                let dir = data.join(dir);
                let (tracks, ids) = ewap::load(&dir.join("obsmat.txt"), frame_seconds, dt)?;
                let groups = ewap::load_groups(&dir.join("groups.txt"))?;
                let h = Homography::load(&dir.join("H.txt"))?;
                let image = maps::load_png(&dir.join("map.png"))?;
                (tracks, groups, ids, maps::grid_from_image(&image, &h, res))
            }
            Source::Vsp { file, units, map } => {
                let path = data.join(file);
                let vsp = ucy::load(&path, units)?;
                let tracks = vsp.tracks(MIN_CONTROL_POINTS, dt);
                let prims = match map {
                    VspMap::None => Primitives::default(),
                    VspMap::Primitives(f) => Primitives::load(&data.join(f))?,
                    VspMap::OwnLines => Primitives {
                        lines: vsp.lines.clone(),
                        circles: Vec::new(),
                    },
                };
                let grid = grid_around(&tracks, &prims, res);
                (tracks, Vec::new(), vsp.splines.len(), grid)
            }
        };
        let map = ObstacleMap::new(grid.boundary_segments(), params.obs_range);
        let companion_eligible = tracks.iter().map(|t| companion_eligible(t, params.dt)).collect();
        let scene = Scene {
            name: self.name.into(),
            grid,
            map,
            kind: SceneKind::Recorded {
                tracks,
                companion_eligible,
                groups,
            },
        };
        Ok((scene, LoadReport { people_in_file: people }))
    }
}

/// A grid covering the tracks and the primitives with 1 m to spare, with the primitives drawn in.
fn grid_around(tracks: &[crate::track::Track], prims: &Primitives, res: f32) -> OccupancyGrid {
    let mut lo = Point::new(f32::INFINITY, f32::INFINITY);
    let mut hi = Point::new(f32::NEG_INFINITY, f32::NEG_INFINITY);
    let pts = tracks
        .iter()
        .flat_map(|t| t.points.iter().copied())
        .chain(prims.lines.iter().flat_map(|&(a, b)| [a, b]))
        .chain(
            prims
                .circles
                .iter()
                .flat_map(|&(c, r)| [Point::new(c.x - r, c.y - r), Point::new(c.x + r, c.y + r)]),
        );
    for p in pts {
        lo = Point::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Point::new(hi.x.max(p.x), hi.y.max(p.y));
    }
    if !lo.x.is_finite() {
        (lo, hi) = (Point::new(0.0, 0.0), Point::new(1.0, 1.0));
    }
    let mut grid = OccupancyGrid::new(
        Point::new(lo.x - 1.0, lo.y - 1.0),
        Point::new(hi.x + 1.0, hi.y + 1.0),
        res,
    );
    prims.draw(&mut grid);
    grid
}

/// What `rpl-train dataset info` reports per scene.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SceneSummary {
    pub scene: String,
    pub paper_name: String,
    pub role: String,
    /// Distinct ids (EWAP) or splines (UCY) in the file.
    pub people_in_file: usize,
    /// Trajectories loaded (UCY: splines with at least 3 control points).
    pub trajectories: usize,
    pub companion_eligible: usize,
    pub duration_s: f32,
    pub median_speed_mps: f32,
    pub map_width_m: f32,
    pub map_height_m: f32,
    /// Share of the map's cells that are occupied.
    pub map_occupancy: f64,
    /// Share of the trajectories' 0.1 s samples that fall on occupied cells (near 0 when the map and the
    /// trajectories are aligned).
    pub samples_on_obstacles: f64,
}

impl SceneSummary {
    pub fn of(def: &SceneDef, scene: &Scene, report: &LoadReport, dt: f32) -> Self {
        let (tracks, eligible) = match &scene.kind {
            SceneKind::Recorded {
                tracks,
                companion_eligible,
                ..
            } => (tracks.as_slice(), companion_eligible.iter().filter(|&&e| e).count()),
            SceneKind::Corridor => (&[][..], 0),
        };
        let first = tracks.iter().map(|t| t.start).min().unwrap_or(0);
        let last = tracks.iter().map(|t| t.end()).max().unwrap_or(0);
        let mut speeds: Vec<f32> = tracks
            .iter()
            .flat_map(|t| t.points.windows(2).map(|w| w[0].distance(w[1]) / dt))
            .collect();
        speeds.sort_by(f32::total_cmp);
        let samples: usize = tracks.iter().map(|t| t.points.len()).sum();
        let on_obstacles = tracks
            .iter()
            .flat_map(|t| t.points.iter())
            .filter(|&&p| scene.grid.is_occupied(p))
            .count();
        let g = &scene.grid;
        SceneSummary {
            scene: def.name.into(),
            paper_name: def.paper_name.into(),
            role: format!("{:?}", def.role).to_lowercase(),
            people_in_file: report.people_in_file,
            trajectories: tracks.len(),
            companion_eligible: eligible,
            duration_s: (last - first) as f32 * dt,
            median_speed_mps: speeds.get(speeds.len() / 2).copied().unwrap_or(0.0),
            map_width_m: g.width as f32 * g.resolution,
            map_height_m: g.height as f32 * g.resolution,
            map_occupancy: g.occupancy(),
            samples_on_obstacles: if samples > 0 {
                on_obstacles as f64 / samples as f64
            } else {
                0.0
            },
        }
    }
}
