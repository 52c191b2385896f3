//! What a top-down drawing of one env needs, in road coordinates [m]: the road, the
//! kick plate, the obstacle boxes, the car's footprint and velocity, and the ray fan
//! with the distances just observed. Geometry is computed here from the simulator's
//! own parameters so that no formula (lane centres, the footprint's offset from the
//! centre of gravity, ray azimuths) is written again in Python.

use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vehicle_sim::observation::index;
use vehicle_sim::Env;

/// The drawing geometry of `env` as a dict of floats and float64 arrays.
pub fn scene<'py>(py: Python<'py>, env: &Env) -> PyResult<Bound<'py, PyDict>> {
    let config = env.config();
    let chassis = &config.vehicle.chassis;
    let road = &config.road;
    let params = &config.scenario;
    let state = env.vehicle();
    let (sin, cos) = state.yaw.sin_cos();
    let at = |ahead: f64, left: f64| [state.x + ahead * cos - left * sin, state.y + ahead * sin + left * cos];

    let off = chassis.body_centre_offset();
    let (half_length, half_width) = (0.5 * chassis.length, 0.5 * chassis.width);
    let corners = [
        (half_length, half_width),
        (half_length, -half_width),
        (-half_length, -half_width),
        (-half_length, half_width),
    ];
    let car = Array2::from_shape_fn((4, 2), |(c, k)| at(off + corners[c].0, corners[c].1)[k]);

    let reach = chassis.cg_to_front_bumper();
    let origin = at(reach, 0.0);
    let rays = &env.observation()[index::RAYS..];
    let ends = Array2::from_shape_fn((rays.len(), 2), |(r, k)| {
        let (s, c) = (state.yaw + config.sensor.azimuth(r)).sin_cos();
        origin[k] + f64::from(rays[r]) * [c, s][k]
    });

    let obstacles = Array2::from_shape_fn((env.scenario().obstacles.len(), 4), |(o, k)| {
        let placement = &env.scenario().obstacles[o];
        let near = params.kick_plate_x + placement.distance;
        let y = road.lane_centre(placement.lane);
        [near, y - 0.5 * params.obstacle_width, near + params.obstacle_length, y + 0.5 * params.obstacle_width][k]
    });

    let dict = PyDict::new(py);
    dict.set_item("car", car.into_pyarray(py))?;
    dict.set_item("position", vec![state.x, state.y].into_pyarray(py))?;
    dict.set_item("yaw", state.yaw)?;
    dict.set_item("velocity", vec![state.vx, state.vy].into_pyarray(py))?;
    dict.set_item("ray_origin", origin.to_vec().into_pyarray(py))?;
    dict.set_item("ray_ends", ends.into_pyarray(py))?;
    dict.set_item("obstacles", obstacles.into_pyarray(py))?;
    dict.set_item("kick_plate_x", params.kick_plate_x)?;
    dict.set_item("kicked", env.kicked())?;
    dict.set_item("lanes", road.lanes)?;
    dict.set_item("lane_width", road.lane_width)?;
    dict.set_item("road_half_width", road.half_width())?;
    dict.set_item("time", env.time())?;
    Ok(dict)
}
