"""The telemetry channels: one table that drives the schemas, writer, reader, export and docs.

A chuteviz channel is a topic with a protobuf message of ``double`` fields in the package
``chuteviz.v2``. Field 1 is always ``t_s``, the simulation time; the others come from
trajectory columns (:data:`chuteviz.physics.layout.COLUMNS`, whose units and meanings they
take), each scaled by a constant (radians become degrees on the wire). Adding a channel is
one :class:`Channel` entry in ``CHANNELS``. Adding a field means appending it to its channel:
numbers are assigned in order and are part of the contract, so never reorder or remove
fields. Renaming one is a new package.

``chuteviz.v2`` differs from ``chuteviz.v1`` by one field name, at the same number:
``Resonance.natural_frequency_seed_hz`` became ``natural_frequency_ivb_hz`` (the seed
paper's Section IV.B chain; "seed" now means only random seeds), and by two appended fields,
``FlightState.wind_up_m_s`` and ``State.air_path_m`` (turbulence). v1 logs still read, with
the renamed field under its v2 name (:data:`V1_FIELD_NAMES`) and the new ones at their v1
values (:data:`V1_ABSENT_FIELDS`).

``/tf`` is the Foxglove ``foxglove.FrameTransforms`` schema, so Foxglove and Rerun can
place the frames; its layout is fixed by Foxglove.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from chuteviz.physics.layout import COLUMN

PACKAGE = "chuteviz.v2"
PROTO_FILE = "chuteviz/v2/chute.proto"
#: Packages the reader accepts, newest first.
READABLE_PACKAGES = ("chuteviz.v2", "chuteviz.v1")
#: v2 field name -> its name in chuteviz.v1 (same field number), where they differ.
V1_FIELD_NAMES = {"natural_frequency_ivb_hz": "natural_frequency_seed_hz"}
#: v2 fields that v1 logs do not have, and the value they read as there: v1 had no vertical
#: wind, so it was exactly 0; the air path it did not record.
V1_ABSENT_FIELDS = {"wind_up_m_s": 0.0, "air_path_m": float("nan")}
DEG = 180.0 / np.pi
#: fields after t_s a channel can have: numbers 2-15, one-byte tags (telemetry._wire)
MAX_FIELDS = 14


@dataclass(frozen=True)
class Field:
    """One ``double`` field: ``value = trajectory[column] * scale``. Its unit and meaning
    are the column's (:data:`chuteviz.physics.layout.COLUMNS`), with degrees for a scaled
    angle; ``note`` is added to the meaning, ``doc`` replaces it (a field that is not a
    trajectory column, as in ``/chute/modes``, has both its own ``unit`` and ``doc``)."""

    name: str
    column: str
    scale: float = 1.0
    note: str = ""
    doc: str = ""
    unit: str = ""

    def __post_init__(self):
        col = COLUMN.get(self.column)
        if col is None and not (self.doc and self.unit):
            raise ValueError(f"telemetry field {self.name}: {self.column!r} is not an output "
                             "column (chuteviz.physics.layout.COLUMNS)")
        if not self.unit:
            unit = col.unit.replace("rad", "deg") if self.scale == DEG else col.unit
            object.__setattr__(self, "unit", unit)
        if not self.doc:
            object.__setattr__(self, "doc", col.doc + self.note)


@dataclass(frozen=True)
class Channel:
    """A topic and its message (``chuteviz.v2.<message>``)."""

    topic: str
    message: str
    doc: str
    fields: tuple[Field, ...]

    def __post_init__(self):
        if len(self.fields) > MAX_FIELDS:
            raise ValueError(f"channel {self.topic}: {len(self.fields)} fields; the encoder "
                             f"writes one-byte protobuf tags, so at most {MAX_FIELDS} after t_s")

    @property
    def schema_name(self) -> str:
        return f"{PACKAGE}.{self.message}"

    @property
    def field_numbers(self) -> dict[str, int]:
        """Wire field numbers: t_s is 1, then the fields in order from 2."""
        return {"t_s": 1, **{f.name: i + 2 for i, f in enumerate(self.fields)}}


F = Field
V1 = " (not in chuteviz.v1)"
#: The chuteviz channels: which output columns each message carries, in wire order. Field
#: numbers follow the order: append, never reorder or remove.
CHANNELS: tuple[Channel, ...] = (
    Channel("/chute/attitude", "Attitude",
            "Attitude of the symmetry axis (seed 3-2-1 Euler angles)", (
        F("pitch_deg", "pitch_rad", DEG),
        F("yaw_deg", "yaw_rad", DEG),
        F("heading_deg", "heading_rad", DEG),
        F("total_angle_of_attack_deg", "total_angle_of_attack_rad", DEG),
        F("tilt_deg", "tilt_rad", DEG),
    )),
    Channel("/chute/rates", "Rates", "Body angular rates", (
        F("pitch_rate_deg_s", "pitch_rate_rad_s", DEG),
        F("yaw_rate_deg_s", "yaw_rate_rad_s", DEG),
        F("rss_rate_deg_s", "rss_rate_rad_s", DEG),
    )),
    Channel("/chute/cg", "CenterOfGravity", "System CG and mass properties", (
        F("cg_east_m", "cg_east_m"),
        F("cg_north_m", "cg_north_m"),
        F("cg_up_m", "altitude_m"),
        F("payload_to_cg_m", "payload_to_cg_m"),
        F("canopy_to_cg_m", "canopy_to_cg_m"),
        F("cg_fraction", "cg_fraction"),
        F("apparent_mass_kg", "apparent_mass_kg"),
        F("total_inertia_kg_m2", "total_inertia_kg_m2"),
    )),
    Channel("/chute/flight", "FlightState", "Flight condition at the canopy", (
        F("altitude_m", "altitude_m"),
        F("airspeed_m_s", "airspeed_m_s"),
        F("descent_rate_m_s", "descent_rate_m_s"),
        F("mach", "mach"),
        F("dynamic_pressure_pa", "dynamic_pressure_pa"),
        F("reynolds", "reynolds"),
        F("density_kg_m3", "density_kg_m3"),
        F("temperature_k", "temperature_k"),
        F("wind_east_m_s", "wind_east_m_s"),
        F("wind_north_m_s", "wind_north_m_s"),
        F("wind_up_m_s", "wind_up_m_s", note=V1),
    )),
    Channel("/chute/state", "State",
            "chuteviz extension: the rest of the state, so that a log rebuilds the whole "
            "trajectory", (
        F("u_m_s", "u_m_s"),
        F("v_m_s", "v_m_s"),
        F("w_m_s", "w_m_s"),
        F("velocity_east_m_s", "velocity_east_m_s"),
        F("velocity_north_m_s", "velocity_north_m_s"),
        F("velocity_up_m_s", "velocity_up_m_s"),
        F("payload_speed_m_s", "payload_speed_m_s"),
        F("speed_of_sound_m_s", "speed_of_sound_m_s"),
        F("viscosity_pa_s", "viscosity_pa_s"),
        F("canopy_altitude_m", "canopy_altitude_m"),
        F("payload_altitude_m", "payload_altitude_m"),
        F("shedding_phase_rad", "shedding_phase_rad"),
        F("air_path_m", "air_path_m", note=V1),
    )),
    Channel("/chute/resonance", "Resonance",
            "Vortex-shedding frequency against the pendulum frequency (seed IV.B), at the "
            "actual flight condition", (
        F("natural_frequency_hz", "natural_frequency_hz"),
        F("pvs_frequency_hz", "pvs_frequency_hz"),
        F("frequency_margin_pct", "frequency_margin_pct"),
        F("strouhal", "strouhal"),
        F("natural_frequency_ivb_hz", "natural_frequency_ivb_hz"),
        F("natural_frequency_5dof_hz", "natural_frequency_5dof_hz"),
    )),
)

#: ``/chute/modes``: the linear modes along a run (``chuteviz stability``), in their own log
#: (``modes.mcap``) because they come from the linearisation, not from the integrator.
MODES = Channel("/chute/modes", "Modes",
                "Linear modes about steady descent at the run's altitude (docs/stability.md)", (
    F("altitude_m", "altitude_m", doc="CG altitude of the run at t_s"),
    F("pitch_pendulum_natural_frequency_hz", "pitch_pendulum_natural_frequency_hz", unit="Hz",
      doc="undamped natural frequency of the pitch-plane pendulum (NaN: statically "
          "divergent)"),
    F("pitch_pendulum_damping_ratio", "pitch_pendulum_damping_ratio", unit="-",
      doc="its damping ratio, -Re(λ) / abs(λ) (-1: a real growing root)"),
    F("yaw_pendulum_natural_frequency_hz", "yaw_pendulum_natural_frequency_hz", unit="Hz",
      doc="the same, yaw plane"),
    F("yaw_pendulum_damping_ratio", "yaw_pendulum_damping_ratio", unit="-",
      doc="the same, yaw plane"),
    F("min_damping_ratio", "min_damping_ratio", unit="-",
      doc="least damping ratio of all modes"),
    F("max_growth_rate_1_s", "max_growth_rate_1_s", unit="1/s",
      doc="largest real part of all eigenvalues (> 0: unstable)"),
))
MODES_PROTO_FILE = "chuteviz/v2/modes.proto"

#: ``/chute/reconstruction`` and ``/chute/biases``: what a reconstruction of a test
#: (``chuteviz reconstruct``) adds to the run channels: the smoother's 1-sigma of the
#: channels it estimates, the spin about the symmetry axis (which the 5-DOF model leaves
#: out), and the sensor biases (docs/reconstruction.md). A run log has neither.
_S = " (smoother 1-sigma)"
_P = " (smoother 1-sigma of the IMU point's; the CG's differs by the attitude's times the lever)"
RECONSTRUCTION = Channel(
    "/chute/reconstruction", "Reconstruction",
    "A test's reconstruction: the spin and the smoother's 1-sigma", (
        F("spin_rate_deg_s", "spin_rate_rad_s", DEG, unit="deg/s",
          doc="rate about the symmetry axis, payload to canopy positive (a swivel, or the "
              "spin under a drogue; not in the 5-DOF model)"),
        F("sigma_tilt_deg", "sigma_tilt_rad", DEG, unit="deg", doc="tilt_deg" + _S),
        F("sigma_pitch_deg", "sigma_pitch_rad", DEG, unit="deg", doc="pitch_deg" + _S),
        F("sigma_yaw_deg", "sigma_yaw_rad", DEG, unit="deg", doc="yaw_deg" + _S),
        F("sigma_east_m", "sigma_east_m", unit="m", doc="cg_east_m" + _P),
        F("sigma_north_m", "sigma_north_m", unit="m", doc="cg_north_m" + _P),
        F("sigma_altitude_m", "sigma_altitude_m", unit="m", doc="altitude_m" + _P),
        F("sigma_velocity_east_m_s", "sigma_velocity_east_m_s", unit="m/s",
          doc="velocity_east_m_s" + _S),
        F("sigma_velocity_north_m_s", "sigma_velocity_north_m_s", unit="m/s",
          doc="velocity_north_m_s" + _S),
        F("sigma_velocity_up_m_s", "sigma_velocity_up_m_s", unit="m/s",
          doc="velocity_up_m_s" + _S),
        F("sigma_wind_east_m_s", "sigma_wind_east_m_s", unit="m/s",
          doc="wind_east_m_s, 1-sigma (the estimate's scatter, the velocity's, the drag "
              "lag's)"),
        F("sigma_wind_north_m_s", "sigma_wind_north_m_s", unit="m/s",
          doc="wind_north_m_s, 1-sigma"),
    ))
#: ``/chute/biases``: the sensor biases a reconstruction estimated (with ``/chute/reconstruction``)
BIASES = Channel(
    "/chute/biases", "SensorBiases", "A test's reconstruction: the IMU biases as estimated", (
        F("gyro_bias_x_deg_s", "gyro_bias_x_rad_s", DEG, unit="deg/s",
          doc="gyro bias, IMU x, as estimated"),
        F("gyro_bias_y_deg_s", "gyro_bias_y_rad_s", DEG, unit="deg/s", doc="gyro bias, IMU y"),
        F("gyro_bias_z_deg_s", "gyro_bias_z_rad_s", DEG, unit="deg/s", doc="gyro bias, IMU z"),
        F("accel_bias_x_m_s2", "accel_bias_x_m_s2", unit="m/s^2",
          doc="accelerometer bias, IMU x, as estimated"),
        F("accel_bias_y_m_s2", "accel_bias_y_m_s2", unit="m/s^2",
          doc="accelerometer bias, IMU y"),
        F("accel_bias_z_m_s2", "accel_bias_z_m_s2", unit="m/s^2",
          doc="accelerometer bias, IMU z"),
    ))
RECONSTRUCTION_CHANNELS = (RECONSTRUCTION, BIASES)
RECONSTRUCTION_PROTO_FILE = "chuteviz/v2/reconstruction.proto"
del F, V1, _S, _P

TF_TOPIC = "/tf"
TF_SCHEMA = "foxglove.FrameTransforms"
TF_PARENT = "world"
#: /tf child frames and the columns of their ENU translation; all share the attitude
#: quaternion quat_x/y/z/w (display frame: z from payload up to the canopy).
TF_FRAMES: tuple[tuple[str, tuple[str, str, str]], ...] = (
    ("cg", ("cg_east_m", "cg_north_m", "altitude_m")),
    ("payload", ("payload_east_m", "payload_north_m", "payload_altitude_m")),
    ("canopy", ("canopy_east_m", "canopy_north_m", "canopy_altitude_m")),
)
TF_ROTATION = ("quat_x", "quat_y", "quat_z", "quat_w")


def wire_name(field_name: str, package: str) -> str:
    """The name a field has in a schema package (v1 names differ for a few fields)."""
    return V1_FIELD_NAMES.get(field_name, field_name) if package == "chuteviz.v1" else field_name


def channel(topic: str) -> Channel:
    for c in CHANNELS + (MODES,) + RECONSTRUCTION_CHANNELS:
        if c.topic == topic:
            return c
    raise KeyError(topic)


def covered_columns() -> set[str]:
    """Trajectory columns a log carries (time_s is every message's t_s)."""
    cols = {"time_s"} | {f.column for c in CHANNELS for f in c.fields}
    cols |= {col for _, cs in TF_FRAMES for col in cs} | set(TF_ROTATION)
    return cols




# ------------------------------------------------------------------------------------------
# protobuf schemas
# ------------------------------------------------------------------------------------------

def _schema_bytes(chans: tuple[Channel, ...], proto_file: str) -> bytes:
    """Serialized FileDescriptorSet of one .proto file holding the channels' messages."""
    from google.protobuf import descriptor_pb2

    fdp = descriptor_pb2.FileDescriptorProto(name=proto_file, package=PACKAGE, syntax="proto3")
    for ch in chans:
        m = fdp.message_type.add(name=ch.message)
        for name, number in ch.field_numbers.items():
            m.field.add(name=name, number=number,
                        type=descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE,
                        label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL)
    return descriptor_pb2.FileDescriptorSet(file=[fdp]).SerializeToString()


@lru_cache(maxsize=None)
def custom_schema_bytes() -> bytes:
    """Serialized FileDescriptorSet of ``chuteviz/v2/chute.proto`` (all chuteviz messages)."""
    return _schema_bytes(CHANNELS, PROTO_FILE)


@lru_cache(maxsize=None)
def modes_schema_bytes() -> bytes:
    """Serialized FileDescriptorSet of ``chuteviz/v2/modes.proto`` (``/chute/modes``)."""
    return _schema_bytes((MODES,), MODES_PROTO_FILE)


@lru_cache(maxsize=None)
def reconstruction_schema_bytes() -> bytes:
    """Serialized FileDescriptorSet of ``chuteviz/v2/reconstruction.proto``
    (``/chute/reconstruction`` and ``/chute/biases``)."""
    return _schema_bytes(RECONSTRUCTION_CHANNELS, RECONSTRUCTION_PROTO_FILE)


@lru_cache(maxsize=None)
def tf_schema_bytes() -> bytes:
    """Serialized FileDescriptorSet of foxglove.FrameTransforms and its dependencies, from the
    official ``foxglove-schemas-protobuf`` package."""
    from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
    from google.protobuf import descriptor_pb2

    seen: dict[str, descriptor_pb2.FileDescriptorProto] = {}

    def add(fd):
        for dep in fd.dependencies:
            add(dep)
        if fd.name not in seen:
            proto = descriptor_pb2.FileDescriptorProto()
            fd.CopyToProto(proto)
            seen[fd.name] = proto

    add(FrameTransforms.DESCRIPTOR.file)
    return descriptor_pb2.FileDescriptorSet(file=list(seen.values())).SerializeToString()


def markdown_table() -> str:
    """The channel reference table for docs/telemetry.md."""
    lines = ["| topic | schema | field | unit | meaning |", "|---|---|---|---|---|"]
    for ch in CHANNELS:
        lines.append(f"| `{ch.topic}` | `{ch.schema_name}` | `t_s` | s | simulation time |")
        for f in ch.fields:
            lines.append(f"| | | `{f.name}` | {f.unit} | {f.doc} |")
    lines.append(f"| `{MODES.topic}` | `{MODES.schema_name}` | `t_s` | s | simulation time "
                 "(`modes.mcap` of `chuteviz stability`) |")
    for f in MODES.fields:
        lines.append(f"| | | `{f.name}` | {f.unit} | {f.doc} |")
    for ch in RECONSTRUCTION_CHANNELS:
        lines.append(f"| `{ch.topic}` | `{ch.schema_name}` | `t_s` | s | "
                     "time since release (`chuteviz reconstruct` logs only) |")
        for f in ch.fields:
            lines.append(f"| | | `{f.name}` | {f.unit} | {f.doc} |")
    lines.append(f"| `{TF_TOPIC}` | `{TF_SCHEMA}` | `{TF_PARENT}` → `cg`, `payload`, `canopy` "
                 "| m, - | translation (ENU) and rotation quaternion of each frame |")
    return "\n".join(lines)


if __name__ == "__main__":  # python -m chuteviz.telemetry.channels > table for docs
    print(markdown_table())
