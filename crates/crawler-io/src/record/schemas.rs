//! JSON schemas (jsonschema) of the recorded channels: the raw `/crawler/*` and `/run/config`
//! messages, and the Foxglove well-known schemas as Foxglove documents their JSON layout
//! (`foxglove.Grid`, `PoseInFrame`, `PosesInFrame`, `FrameTransform`, `SceneUpdate`).

use serde_json::{Value, json};

fn num(description: &str) -> Value {
    json!({ "type": "number", "description": description })
}

fn int(description: &str) -> Value {
    json!({ "type": "integer", "minimum": 0, "description": description })
}

fn time(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "time",
        "description": description,
        "properties": {
            "sec": { "type": "integer", "minimum": 0 },
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 }
        }
    })
}

fn duration(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "duration",
        "description": description,
        "properties": {
            "sec": { "type": "integer" },
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 }
        }
    })
}

fn xyz(title: &str, description: &str) -> Value {
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": { "x": num("x coordinate"), "y": num("y coordinate"), "z": num("z coordinate") }
    })
}

fn quaternion(description: &str) -> Value {
    json!({
        "title": "foxglove.Quaternion",
        "description": description,
        "type": "object",
        "properties": { "x": num("x value"), "y": num("y value"), "z": num("z value"), "w": num("w value") }
    })
}

fn pose(description: &str) -> Value {
    json!({
        "title": "foxglove.Pose",
        "description": description,
        "type": "object",
        "properties": {
            "position": xyz("foxglove.Vector3", "Point denoting position in 3D space"),
            "orientation": quaternion("Quaternion denoting orientation in 3D space")
        }
    })
}

fn color(description: &str) -> Value {
    json!({
        "title": "foxglove.Color",
        "description": description,
        "type": "object",
        "properties": {
            "r": num("Red value between 0 and 1"),
            "g": num("Green value between 0 and 1"),
            "b": num("Blue value between 0 and 1"),
            "a": num("Alpha value between 0 and 1")
        }
    })
}

fn array(items: Value, description: &str) -> Value {
    json!({ "type": "array", "items": items, "description": description })
}

fn object(title: &str, description: &str, properties: Value) -> Value {
    json!({ "title": title, "description": description, "type": "object", "properties": properties })
}

fn enumeration(title: &str, description: &str, values: &[(&str, u32)]) -> Value {
    let one_of: Vec<Value> = values.iter().map(|(name, v)| json!({ "title": name, "const": v })).collect();
    json!({ "title": title, "description": description, "oneOf": one_of })
}

fn top(title: &str, description: &str, properties: Value) -> Vec<u8> {
    let mut v = object(title, description, properties);
    v["$comment"] = json!("crawler-io: field layout of the Foxglove schema of this name");
    serde_json::to_vec_pretty(&v).unwrap_or_default()
}

/// `foxglove.Grid`.
pub fn grid() -> Vec<u8> {
    let numeric = enumeration(
        "foxglove.NumericType",
        "Type of data in the field. Integers are stored using little-endian byte order.",
        &[
            ("UNKNOWN", 0),
            ("UINT8", 1),
            ("INT8", 2),
            ("UINT16", 3),
            ("INT16", 4),
            ("UINT32", 5),
            ("INT32", 6),
            ("FLOAT32", 7),
            ("FLOAT64", 8),
        ],
    );
    let field = object(
        "foxglove.PackedElementField",
        "A field present within each element in a byte array of packed elements.",
        json!({ "name": { "type": "string", "description": "Name of the field" },
                "offset": int("Byte offset from start of data buffer"),
                "type": numeric }),
    );
    top(
        "foxglove.Grid",
        "A 2D grid of data",
        json!({
            "timestamp": time("Timestamp of grid"),
            "frame_id": { "type": "string", "description": "Frame of reference" },
            "pose": pose("Origin of grid's corner relative to frame of reference; grid is positioned in the x-y plane relative to this origin"),
            "column_count": int("Number of grid columns"),
            "cell_size": object("foxglove.Vector2", "Size of single grid cell along x and y axes, relative to `pose`",
                json!({ "x": num("x coordinate length"), "y": num("y coordinate length") })),
            "row_stride": int("Number of bytes between rows in `data`"),
            "cell_stride": int("Number of bytes between cells within a row in `data`"),
            "fields": array(field, "Fields in `data`. `red`, `green`, `blue`, and `alpha` are optional for customizing the grid's color."),
            "data": { "type": "string", "contentEncoding": "base64",
                      "description": "Grid cell data, interpreted using `fields`, in row-major (y-major) order" }
        }),
    )
}

/// `foxglove.PoseInFrame`.
pub fn pose_in_frame() -> Vec<u8> {
    top(
        "foxglove.PoseInFrame",
        "A timestamped pose for an object or reference frame in 3D space",
        json!({
            "timestamp": time("Timestamp of pose"),
            "frame_id": { "type": "string", "description": "Frame of reference for pose position and orientation" },
            "pose": pose("Pose in 3D space")
        }),
    )
}

/// `foxglove.PosesInFrame`.
pub fn poses_in_frame() -> Vec<u8> {
    top(
        "foxglove.PosesInFrame",
        "An array of timestamped poses for an object or reference frame in 3D space",
        json!({
            "timestamp": time("Timestamp of pose"),
            "frame_id": { "type": "string", "description": "Frame of reference for pose position and orientation" },
            "poses": array(pose("A position and orientation"), "Poses in 3D space")
        }),
    )
}

/// `foxglove.FrameTransform`.
pub fn frame_transform() -> Vec<u8> {
    top(
        "foxglove.FrameTransform",
        "A transform between two reference frames in 3D space",
        json!({
            "timestamp": time("Timestamp of transform"),
            "parent_frame_id": { "type": "string", "description": "Name of the parent frame" },
            "child_frame_id": { "type": "string", "description": "Name of the child frame" },
            "translation": xyz("foxglove.Vector3", "Translation component of the transform"),
            "rotation": quaternion("Rotation component of the transform")
        }),
    )
}

/// `foxglove.SceneUpdate` with every `SceneEntity` primitive array.
pub fn scene_update() -> Vec<u8> {
    let with_pose_size_color = |title: &str, description: &str| {
        object(
            title,
            description,
            json!({ "pose": pose("Position and orientation"),
                    "size": xyz("foxglove.Vector3", "Size along each axis"),
                    "color": color("Color") }),
        )
    };
    let arrow = object(
        "foxglove.ArrowPrimitive",
        "A primitive representing an arrow",
        json!({ "pose": pose("Position of the arrow's tail and orientation of the arrow"),
                "shaft_length": num("Length of the arrow shaft"),
                "shaft_diameter": num("Diameter of the arrow shaft"),
                "head_length": num("Length of the arrow head"),
                "head_diameter": num("Diameter of the arrow head"),
                "color": color("Color of the arrow") }),
    );
    let cylinder = object(
        "foxglove.CylinderPrimitive",
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        json!({ "pose": pose("Position of the center of the cylinder and orientation of the cylinder"),
                "size": xyz("foxglove.Vector3", "Size of the cylinder's bounding box"),
                "bottom_scale": num("0-1, ratio of the diameter of the cylinder's bottom face"),
                "top_scale": num("0-1, ratio of the diameter of the cylinder's top face"),
                "color": color("Color of the cylinder") }),
    );
    let point = xyz("foxglove.Point3", "A point representing a position in 3D space");
    let line = object(
        "foxglove.LinePrimitive",
        "A primitive representing a series of points connected by lines",
        json!({
            "type": enumeration("foxglove.LineType", "Drawing primitive to use for lines",
                &[("LINE_STRIP", 0), ("LINE_LOOP", 1), ("LINE_LIST", 2)]),
            "pose": pose("Origin of lines relative to reference frame"),
            "thickness": num("Line thickness"),
            "scale_invariant": { "type": "boolean", "description": "Whether `thickness` is in screen pixels (true) or world units (false)" },
            "points": array(point.clone(), "Points along the line"),
            "color": color("Solid color to use for the whole line"),
            "colors": array(color("Color"), "Per-point colors"),
            "indices": array(json!({ "type": "integer", "minimum": 0 }), "Indices into the `points` and `colors` attribute arrays")
        }),
    );
    let triangles = object(
        "foxglove.TriangleListPrimitive",
        "A primitive representing a set of triangles or a surface tiled by triangles",
        json!({
            "pose": pose("Origin of triangles relative to reference frame"),
            "points": array(point, "Vertices to use for triangles, interpreted as a list of triples (0-1-2, 3-4-5, ...)"),
            "color": color("Solid color to use for the whole shape"),
            "colors": array(color("Color"), "Per-vertex colors"),
            "indices": array(json!({ "type": "integer", "minimum": 0 }), "Indices into the `points` and `colors` attribute arrays")
        }),
    );
    let text = object(
        "foxglove.TextPrimitive",
        "A primitive representing a text label",
        json!({ "pose": pose("Position of the center of the text box and orientation of the text"),
                "billboard": { "type": "boolean", "description": "Whether the text should respect `pose.orientation` (false) or always face the camera (true)" },
                "font_size": num("Font size (height of one line of text)"),
                "scale_invariant": { "type": "boolean", "description": "Whether `font_size` is in screen pixels (true) or world units (false)" },
                "color": color("Color of the text"),
                "text": { "type": "string", "description": "Text" } }),
    );
    let model = object(
        "foxglove.ModelPrimitive",
        "A primitive representing a 3D model file loaded from an external URL or embedded data",
        json!({ "pose": pose("Origin of model relative to reference frame"),
                "scale": xyz("foxglove.Vector3", "Scale factor to apply to the model along each axis"),
                "color": color("Solid color to use for the whole model if `override_color` is true"),
                "override_color": { "type": "boolean", "description": "Whether to use the color specified in `color` instead of any materials embedded in the original model" },
                "url": { "type": "string", "description": "URL pointing to model file" },
                "media_type": { "type": "string", "description": "Media type of embedded model" },
                "data": { "type": "string", "contentEncoding": "base64", "description": "Embedded model" } }),
    );
    let entity = object(
        "foxglove.SceneEntity",
        "A visual element in a 3D scene",
        json!({
            "timestamp": time("Timestamp of the entity"),
            "frame_id": { "type": "string", "description": "Frame of reference" },
            "id": { "type": "string", "description": "Identifier for the entity; replaces a prior entity with the same id on the same topic" },
            "lifetime": duration("Length of time (relative to `timestamp`) after which the entity is removed; zero: until replaced or deleted"),
            "frame_locked": { "type": "boolean", "description": "Whether the entity follows the frame specified in `frame_id` as it moves (true)" },
            "metadata": array(object("foxglove.KeyValuePair", "A key with its associated value",
                json!({ "key": { "type": "string" }, "value": { "type": "string" } })), "Additional user-provided metadata"),
            "arrows": array(arrow, "Arrow primitives"),
            "cubes": array(with_pose_size_color("foxglove.CubePrimitive", "A primitive representing a cube or rectangular prism"), "Cube primitives"),
            "spheres": array(with_pose_size_color("foxglove.SpherePrimitive", "A primitive representing a sphere or ellipsoid"), "Sphere primitives"),
            "cylinders": array(cylinder, "Cylinder primitives"),
            "lines": array(line, "Line primitives"),
            "triangles": array(triangles, "Triangle list primitives"),
            "texts": array(text, "Text primitives"),
            "models": array(model, "Model primitives")
        }),
    );
    let deletion = object(
        "foxglove.SceneEntityDeletion",
        "Command to remove previously published entities",
        json!({
            "timestamp": time("Timestamp of the deletion"),
            "type": enumeration("foxglove.SceneEntityDeletionType", "Type of deletion action to perform",
                &[("MATCHING_ID", 0), ("ALL", 1)]),
            "id": { "type": "string", "description": "Identifier which must match if `type` is `MATCHING_ID`" }
        }),
    );
    top(
        "foxglove.SceneUpdate",
        "An update to the entities displayed in a 3D scene",
        json!({
            "deletions": array(deletion, "Scene entities to delete"),
            "entities": array(entity, "Scene entities to add or replace")
        }),
    )
}

/// Schema of `/crawler/command`.
pub fn command() -> Vec<u8> {
    top(
        "crawler.Command",
        "The motion command of one step, body frame: translate then rotate",
        json!({
            "step": int("Step number (1-based: the k-th move)"),
            "dx_m": num("Forward translation in metres"),
            "dy_m": num("Leftward translation in metres"),
            "dyaw_rad": num("Counter-clockwise rotation in radians, after the translation"),
            "executed": { "type": ["object", "null"], "description": "What the crawler reported it executed (dx_m, dy_m, dyaw_rad), if known" },
            "collided": { "type": "boolean", "description": "True if the move stopped early at an obstacle" }
        }),
    )
}

/// Schema of `/crawler/sonar`.
pub fn sonar() -> Vec<u8> {
    top(
        "crawler.Sonar",
        "The sonar ranges sensed after a step, in mount order",
        json!({
            "step": int("Step number (0: before the first move)"),
            "ranges_m": array(json!({ "type": ["number", "null"] }), "Range in metres, null for no echo")
        }),
    )
}

/// Schema of `/crawler/imu`.
pub fn imu() -> Vec<u8> {
    top(
        "crawler.Imu",
        "The IMU readings taken after a step",
        json!({
            "step": int("Step number"),
            "readings": array(json!({
                "type": "object",
                "properties": {
                    "kind": { "type": "string", "enum": ["absolute_yaw", "delta_yaw"] },
                    "yaw_rad": num("Absolute yaw in radians (kind absolute_yaw)"),
                    "dyaw_rad": num("Change of yaw over the last move in radians (kind delta_yaw)")
                }
            }), "Readings in the order they were taken")
        }),
    )
}

/// Schema of `/crawler/truth`.
pub fn truth() -> Vec<u8> {
    top(
        "crawler.Truth",
        "The true pose after a step (simulator or external tracker), map frame",
        json!({
            "step": int("Step number"),
            "x_m": num("x in metres"),
            "y_m": num("y in metres"),
            "yaw_rad": { "type": ["number", "null"], "description": "Yaw in radians, null if the tracker gives none" }
        }),
    )
}

/// Schema of `/world/edit`.
pub fn world_edit() -> Vec<u8> {
    top(
        "crawler.WorldEdit",
        "A change of the simulated world, made after a step (before the next move)",
        json!({
            "step": int("The step after which the edit was made"),
            "kind": { "type": "string", "enum": ["door", "obstacle"] },
            "id": { "type": "string", "description": "The door's or obstacle's id in the world file" },
            "open": { "type": "boolean", "description": "Door: open after the edit" },
            "x_m": num("Obstacle: new centre x in metres"),
            "y_m": num("Obstacle: new centre y in metres")
        }),
    )
}

/// Schema of `/run/config`.
pub fn run_config() -> Vec<u8> {
    top(
        "crawler.RunConfig",
        "The run's effective configuration, written once at the start",
        json!({
            "format_version": int("Version of this recording layout (1)"),
            "source": { "type": "string", "description": "What produced the run: sim, real, replay, ..." },
            "config_toml": { "type": "string", "description": "The effective configuration as TOML" },
            "seed": int("The run's random seed"),
            "geometry": { "type": "object", "description": "The crawler geometry (radius_m, sonars)" },
            "start_pose": { "type": "object", "description": "The start pose (x_m, y_m, yaw_rad)" },
            "step_period_s": num("Log time per step in seconds")
        }),
    )
}
