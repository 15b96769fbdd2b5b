//! A URDF's collision meshes as contact hulls (`Chain::collision_shapes`): a unit cube as
//! binary and ASCII STL, OBJ and COLLADA (Z_UP and Y_UP, in centimetres, placed by node
//! transforms), and the meshes that cannot be used named with their reasons.
#![cfg(feature = "tball")]

use std::path::Path;

use motorskill_sim::chain::{Chain, LinkGeometry, LinkShape, Unused};

/// The unit cube's corners.
const CORNERS: [[f32; 3]; 8] = [
    [0., 0., 0.],
    [1., 0., 0.],
    [1., 1., 0.],
    [0., 1., 0.],
    [0., 0., 1.],
    [1., 0., 1.],
    [1., 1., 1.],
    [0., 1., 1.],
];

/// Its 12 triangles (corner indices).
const TRIANGLES: [[usize; 3]; 12] = [
    [0, 2, 1],
    [0, 3, 2],
    [4, 5, 6],
    [4, 6, 7],
    [0, 1, 5],
    [0, 5, 4],
    [1, 2, 6],
    [1, 6, 5],
    [2, 3, 7],
    [2, 7, 6],
    [3, 0, 4],
    [3, 4, 7],
];

fn binary_stl() -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(TRIANGLES.len() as u32).to_le_bytes());
    for t in TRIANGLES {
        b.extend_from_slice(&[0u8; 12]);
        for &i in &t {
            for c in CORNERS[i] {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    b
}

fn ascii_stl() -> String {
    let mut s = String::from("solid cube\n");
    for t in TRIANGLES {
        s += "  facet normal 0 0 0\n    outer loop\n";
        for &i in &t {
            let [x, y, z] = CORNERS[i];
            s += &format!("      vertex {x} {y} {z}\n");
        }
        s += "    endloop\n  endfacet\n";
    }
    s + "endsolid cube\n"
}

fn obj() -> String {
    let mut s = String::from("o cube\n");
    for [x, y, z] in CORNERS {
        s += &format!("v {x} {y} {z}\n");
    }
    for [a, b, c] in TRIANGLES {
        s += &format!("f {} {} {}\n", a + 1, b + 1, c + 1);
    }
    s
}

/// The cube in centimetres (corners 0 and 100) as one COLLADA geometry `cube` with the
/// given primitives element.
fn dae_geometry(primitives: &str) -> String {
    let positions: Vec<String> = CORNERS
        .iter()
        .flatten()
        .map(|v| format!("{}", v * 100.0))
        .collect();
    format!(
        r##"<geometry id="cube" name="cube"><mesh>
      <source id="cube-positions">
        <float_array id="cube-positions-array" count="24">{}</float_array>
        <technique_common>
          <accessor source="#cube-positions-array" count="8" stride="3">
            <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
          </accessor>
        </technique_common>
      </source>
      <vertices id="cube-vertices"><input semantic="POSITION" source="#cube-positions"/></vertices>
      {primitives}
    </mesh></geometry>"##,
        positions.join(" ")
    )
}

fn triangles() -> String {
    let p: Vec<String> = TRIANGLES.iter().flatten().map(|i| i.to_string()).collect();
    format!(
        r##"<triangles count="12"><input semantic="VERTEX" source="#cube-vertices" offset="0"/><p>{}</p></triangles>"##,
        p.join(" ")
    )
}

/// The cube's six faces as a polylist; a second input (offset 1) interleaves its index.
fn polylist() -> String {
    let faces = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 0, 4, 7],
    ];
    let p: Vec<String> = faces.iter().flatten().map(|i| format!("{i} 0")).collect();
    format!(
        r##"<polylist count="6"><input semantic="VERTEX" source="#cube-vertices" offset="0"/><input semantic="NORMAL" source="#cube-positions" offset="1"/><vcount>4 4 4 4 4 4</vcount><p>{}</p></polylist>"##,
        p.join(" ")
    )
}

fn dae(up_axis: &str, libraries: &str, scene: &str) -> String {
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset>
    <created>2024-01-01T00:00:00Z</created>
    <modified>2024-01-01T00:00:00Z</modified>
    <unit name="centimeter" meter="0.01"/>
    <up_axis>{up_axis}</up_axis>
  </asset>
  {libraries}
  {scene}
</COLLADA>
"##
    )
}

/// The cube instanced by one node translated by (10, 20, 30) cm.
fn dae_translated(up_axis: &str) -> String {
    dae(
        up_axis,
        &format!(
            "<library_geometries>{}</library_geometries>",
            dae_geometry(&triangles())
        ),
        r##"<library_visual_scenes><visual_scene id="scene">
      <node id="placed"><translate>10 20 30</translate><instance_geometry url="#cube"/></node>
    </visual_scene></library_visual_scenes>
    <scene><instance_visual_scene url="#scene"/></scene>"##,
    )
}

/// The cube through a node tree: a parent translated by (100, 0, 0) cm and scaled by 2
/// whose child (a matrix translating by (0, 0, 50) cm) rotates the cube 90° about z and
/// instances it; the same child again from the node library by `<instance_node>`, under
/// a parent that first turns 180° about x.
fn dae_nested() -> String {
    dae(
        "Z_UP",
        &format!(
            r##"<library_geometries>{}</library_geometries>
    <library_nodes><node id="turned"><rotate>0 0 1 90</rotate><instance_geometry url="#cube"/></node></library_nodes>"##,
            dae_geometry(&polylist())
        ),
        r##"<library_visual_scenes><visual_scene id="scene">
      <node id="parent"><translate>100 0 0</translate><scale>2 2 2</scale>
        <node id="child"><matrix>1 0 0 0 0 1 0 0 0 0 1 50 0 0 0 1</matrix>
          <node id="grandchild"><rotate>0 0 1 90</rotate><instance_geometry url="#cube"/></node>
        </node>
      </node>
      <node id="flipped"><rotate>1 0 0 180</rotate><instance_node url="#turned"/></node>
    </visual_scene></library_visual_scenes>
    <scene><instance_visual_scene url="#scene"/></scene>"##,
    )
}

/// The cube with no visual scene: its vertices as they are (but in metres).
fn dae_no_scene() -> String {
    dae(
        "Y_UP",
        &format!(
            "<library_geometries>{}</library_geometries>",
            dae_geometry(&triangles())
        ),
        "",
    )
}

fn urdf(meshes: &[(&str, &str)]) -> String {
    let mut s = String::from(
        r#"<robot name="meshes">
  <link name="base"/>
  <link name="arm"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="20" velocity="3"/></joint>
"#,
    );
    for (link, file) in meshes {
        s += &format!(
            r#"  <link name="{link}"><collision><geometry><mesh filename="{file}"/></geometry></collision></link>
  <joint name="fix_{link}" type="fixed"><parent link="arm"/><child link="{link}"/></joint>
"#
        );
    }
    s + "</robot>\n"
}

fn bounds(shape: &LinkShape) -> ([f64; 3], [f64; 3], usize) {
    let LinkGeometry::Hull(points) = &shape.geometry else {
        panic!("{} is not a hull: {:?}", shape.link, shape.geometry);
    };
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi, points.len())
}

fn assert_box(shapes: &[LinkShape], link: &str, lo: [f64; 3], hi: [f64; 3]) {
    let shape = shapes
        .iter()
        .find(|s| s.link == link)
        .unwrap_or_else(|| panic!("no shape for {link}"));
    let (got_lo, got_hi, n) = bounds(shape);
    assert!(n >= 8, "{link}: {n} points");
    for k in 0..3 {
        assert!(
            (got_lo[k] - lo[k]).abs() < 1e-9 && (got_hi[k] - hi[k]).abs() < 1e-9,
            "{link}: bounds {got_lo:?} .. {got_hi:?}, expected {lo:?} .. {hi:?}"
        );
    }
}

fn write(dir: &Path, name: &str, contents: impl AsRef<[u8]>) {
    std::fs::write(dir.join(name), contents).unwrap();
}

fn reason<'a>(unused: &'a [Unused], link: &str) -> &'a str {
    &unused
        .iter()
        .find(|u| u.link == link)
        .unwrap_or_else(|| panic!("{link} is not named unused: {unused:?}"))
        .reason
}

#[test]
fn mesh_files_become_hulls_and_the_unusable_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "cube_binary.stl", binary_stl());
    write(d, "cube_ascii.STL", ascii_stl());
    write(d, "cube.obj", obj());
    std::fs::create_dir(d.join("meshes")).unwrap();
    write(d, "meshes/cube_z.dae", dae_translated("Z_UP"));
    write(d, "meshes/cube_y.dae", dae_translated("Y_UP"));
    write(d, "cube_nested.dae", dae_nested());
    write(d, "cube_no_scene.dae", dae_no_scene());
    write(d, "broken.dae", "<COLLADA><asset>");
    write(d, "cube.ply", "ply\n");
    let text = urdf(&[
        ("stl_binary", "cube_binary.stl"),
        ("stl_ascii", "cube_ascii.STL"),
        ("obj", "cube.obj"),
        ("dae_z", "meshes/cube_z.dae"),
        ("dae_y", "meshes/cube_y.dae"),
        ("dae_nested", "cube_nested.dae"),
        ("dae_no_scene", "cube_no_scene.dae"),
        ("package", "package://robot/meshes/cube.dae"),
        ("missing", "meshes/missing.dae"),
        ("broken", "broken.dae"),
        ("ply", "cube.ply"),
    ]);
    let chain = Chain::from_urdf_str(&text, None, "arm").unwrap();
    let (shapes, unused) = chain.collision_shapes(&text, d);

    let unit = ([0.0; 3], [1.0; 3]);
    assert_box(&shapes, "stl_binary", unit.0, unit.1);
    assert_box(&shapes, "stl_ascii", unit.0, unit.1);
    assert_box(&shapes, "obj", unit.0, unit.1);
    // 100 cm cube moved by (10, 20, 30) cm; Y_UP is not rotated (as rviz and MoveIt).
    for link in ["dae_z", "dae_y"] {
        assert_box(&shapes, link, [0.1, 0.2, 0.3], [1.1, 1.2, 1.3]);
    }
    // The first instance: turned about z (x in [-1, 0], y in [0, 1], z in [0, 1] m),
    // raised by 0.5, doubled and moved by (1, 0, 0): x in [-1, 1], y in [0, 2], z in
    // [1, 3]. The second: turned about z as the first, then about x by 180° (y and z
    // negated): x, y and z in [-1, 0].
    assert_box(&shapes, "dae_nested", [-1.0, -1.0, -1.0], [1.0, 2.0, 3.0]);
    let nested = shapes.iter().find(|s| s.link == "dae_nested").unwrap();
    assert_eq!(bounds(nested).2, 16, "two instances of eight corners");
    assert_box(&shapes, "dae_no_scene", unit.0, unit.1);
    for s in &shapes {
        assert_eq!(s.body, 1, "{} hangs on the arm", s.link);
    }

    assert_eq!(shapes.len(), 7, "{shapes:?}");
    assert_eq!(unused.len(), 4, "{unused:?}");
    assert!(reason(&unused, "package").contains("package://"));
    assert!(!reason(&unused, "missing").is_empty());
    assert!(
        reason(&unused, "broken").starts_with("not a COLLADA file"),
        "{}",
        reason(&unused, "broken")
    );
    assert_eq!(
        reason(&unused, "ply"),
        "not an STL, OBJ or COLLADA (.dae) file"
    );
    let missing = unused.iter().find(|u| u.link == "missing").unwrap();
    assert_eq!(missing.shape, "meshes/missing.dae");
    for u in &unused {
        assert!(!u.reason.contains('\n'), "one line: {u:?}");
    }
}

#[test]
fn a_dae_naming_what_it_lacks_is_unused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases = [
        (
            "bad_index",
            dae(
                "Z_UP",
                &format!(
                    "<library_geometries>{}</library_geometries>",
                    dae_geometry(
                        r##"<triangles count="1"><input semantic="VERTEX" source="#cube-vertices" offset="0"/><p>0 1 8</p></triangles>"##
                    )
                ),
                "",
            ),
            "a primitive names vertex 8 of 8",
        ),
        (
            "no_geometry",
            dae(
                "Z_UP",
                "",
                r##"<library_visual_scenes><visual_scene id="s"><node><instance_geometry url="#nothing"/></node></visual_scene></library_visual_scenes>"##,
            ),
            "<instance_geometry url=\"#nothing\"> names no geometry of the file",
        ),
        (
            "cycle",
            dae(
                "Z_UP",
                r##"<library_nodes><node id="a"><instance_node url="#a"/></node></library_nodes>"##,
                r##"<library_visual_scenes><visual_scene id="s"><node><instance_node url="#a"/></node></visual_scene></library_visual_scenes>"##,
            ),
            "nodes nested deeper than 64 (an <instance_node> cycle?)",
        ),
        (
            "empty",
            dae("Z_UP", "", ""),
            "fewer than 4 vertices, or a non-finite one",
        ),
    ];
    let mut meshes = Vec::new();
    for (name, text, _) in &cases {
        write(d, &format!("{name}.dae"), text);
        meshes.push((*name, format!("{name}.dae")));
    }
    let pairs: Vec<(&str, &str)> = meshes.iter().map(|(l, f)| (*l, f.as_str())).collect();
    let text = urdf(&pairs);
    let chain = Chain::from_urdf_str(&text, None, "arm").unwrap();
    let (shapes, unused) = chain.collision_shapes(&text, d);
    assert!(shapes.is_empty(), "{shapes:?}");
    for (name, _, expected) in &cases {
        assert_eq!(reason(&unused, name), *expected);
    }
}
