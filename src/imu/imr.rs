//! NovAtel Waypoint / Inertial Explorer generic raw IMU file (`.imr`).
//!
//! Layout (public "IMR File" description of Waypoint; all fields packed, byte order by
//! `bIsIntelOrMotorola`):
//!
//! | offset | size | field | meaning |
//! |---:|---:|---|---|
//! | 0 | 8 | `szHeader` | `"$IMURAW\0"` |
//! | 8 | 1 | `bIsIntelOrMotorola` | 0 little-endian, 1 big-endian (every later field) |
//! | 9 | 8 | `dVersionNumber` | Inertial Explorer version, e.g. 8.80 |
//! | 17 | 4 | `bDeltaTheta` | 1: gyro counts are angle increments, 0: rates |
//! | 21 | 4 | `bDeltaVelocity` | 1: accel counts are velocity increments, 0: accelerations |
//! | 25 | 8 | `dDataRateHz` | sample rate (Hz) |
//! | 33 | 8 | `dGyroScaleFactor` | deg per count (increments) or deg/s per count (rates) |
//! | 41 | 8 | `dAccelScaleFactor` | m/s per count (increments) or m/s² per count (rates) |
//! | 49 | 4 | `iUtcOrGpsTime` | 0 unknown (taken as GPS), 1 UTC, 2 GPS seconds of week |
//! | 53 | 4 | `iRcvTimeOrCorrTime` | 0 unknown, 1 receiver time, 2 corrected time |
//! | 57 | 8 | `dTimeTagBias` | known bias between GNSS and IMU time tags |
//! | 65 | 32 | `szImuName` | IMU name |
//! | 97 | 4 | reserved | kept verbatim |
//! | 101 | 32 | `szProgramName` | program that wrote the file |
//! | 133 | 12 | `tCreate` | creation time (six 16-bit integers in public readers) |
//! | 145 | 1 | `bLeverArmValid` | lever arm below is valid |
//! | 146 | 12 | `lXoffset`, `lYoffset`, `lZoffset` | lever arm to the GNSS antenna (int32 each) |
//! | 158 | 354 | reserved | kept verbatim |
//!
//! Then 32-byte records: `f64` time (seconds of week, per `iUtcOrGpsTime`), then
//! `gx gy gz ax ay az` as `i32` counts.
//!
//! Axes: Inertial Explorer's IMU frame is x right, y forward, z up (RFU); the mapping to
//! the body frame FRD is body x = +y, body y = +x, body z = −z (exact). Rates are turned
//! into increments with the header's data rate, as Inertial Explorer does.
//!
//! Round trip: the header is kept as its 512 raw bytes, and counts are recovered exactly
//! from the f64 increments (relative rounding error ≤ 2⁻⁵¹ on |count| < 2³¹ is far below
//! half a count), so IMR → samples → IMR reproduces the file bit for bit.

use super::axes::AxisMapping;
use super::decoder::{RawRecord, RecordStatus};
use super::error::{DecodeError, DecodeErrorKind, hex_preview};
use super::format::ImuFormat;
use super::metadata::{FormatDetails, ImuMetadata, RateSource, Recorded, ScaleFactors, TimeBase};
use super::sample::ImuSample;
use super::source::ByteSource;
use super::writer::WriteError;
use serde::{Deserialize, Serialize};
use std::io::{BufWriter, Read, Write};
use utoipa::ToSchema;

/// The first 8 bytes of every IMR file.
pub const MAGIC: &[u8; 8] = b"$IMURAW\0";
/// Header length (bytes).
pub const HEADER_BYTES: usize = 512;
/// Record length (bytes).
pub const RECORD_BYTES: usize = 32;

const OFF_ENDIAN: usize = 8;
const OFF_VERSION: usize = 9;
const OFF_DELTA_THETA: usize = 17;
const OFF_DELTA_VELOCITY: usize = 21;
const OFF_RATE: usize = 25;
const OFF_GYRO_SF: usize = 33;
const OFF_ACCEL_SF: usize = 41;
const OFF_TIME_TYPE: usize = 49;
const OFF_TIME_CORRECTION: usize = 53;
const OFF_TIME_BIAS: usize = 57;
const OFF_IMU_NAME: usize = 65;
const OFF_PROGRAM_NAME: usize = 101;
const OFF_CREATED: usize = 133;
const OFF_LEVER_VALID: usize = 145;
const OFF_LEVER: usize = 146;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// Sample rates a header may declare (Hz): from one sample a minute to a megahertz. A
/// finite but absurd rate (1e300, 1e-300) decodes into increments that navigate to
/// nothing, so it is refused with the field and its offset instead.
pub const PLAUSIBLE_RATE_HZ: std::ops::RangeInclusive<f64> = 1.0 / 60.0..=1e6;
/// Scale factors a header may declare (deg or m/s per count, or per second for rates):
/// an i32 count of 1e-15 resolves 2e-6″, of 1e3 spans more than any sensor measures.
pub const PLAUSIBLE_SCALE_FACTOR: std::ops::RangeInclusive<f64> = 1e-15..=1e3;

/// An IMR header: the 512 raw bytes, with typed access. Setters write the field in the
/// header's byte order; untouched bytes (reserved fields included) stay as they were.
#[derive(Clone, PartialEq, Eq)]
pub struct ImrHeader {
    bytes: Box<[u8; HEADER_BYTES]>,
}

impl std::fmt::Debug for ImrHeader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.info().fmt(f)
    }
}

/// The header fields in plain form (JSON, summaries).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ImrHeaderInfo {
    /// `bIsIntelOrMotorola == 1`.
    pub big_endian: bool,
    /// `dVersionNumber`: the Inertial Explorer version the file was written for.
    pub version: f64,
    /// `bDeltaTheta`: gyro counts are increments or rates.
    pub gyro_recorded: Recorded,
    /// `bDeltaVelocity`: accelerometer counts are increments or rates.
    pub accel_recorded: Recorded,
    /// `dDataRateHz` (Hz).
    pub data_rate_hz: f64,
    /// `dGyroScaleFactor` as stored: deg per count for increments, deg/s per count for rates.
    pub gyro_scale_factor: f64,
    /// `dAccelScaleFactor` as stored: m/s per count for increments, m/s² per count for rates.
    pub accel_scale_factor: f64,
    /// `iUtcOrGpsTime`: 0 unknown (GPS assumed), 1 UTC, 2 GPS seconds of week.
    pub utc_or_gps_time: i32,
    /// `iRcvTimeOrCorrTime`: 0 unknown, 1 receiver time, 2 corrected time.
    pub receiver_or_corrected_time: i32,
    /// `dTimeTagBias` as stored (the public description gives no unit). Not applied to
    /// the sample times.
    pub time_tag_bias: f64,
    /// `szImuName`.
    pub imu_name: String,
    /// `szProgramName`.
    pub program_name: String,
    /// `tCreate` as six 16-bit integers (year, month, day, hour, minute, second in public
    /// readers).
    pub creation_time_fields: [i16; 6],
    /// `bLeverArmValid`.
    pub lever_arm_valid: bool,
    /// `lXoffset`, `lYoffset`, `lZoffset` as stored.
    pub lever_arm_offsets: [i32; 3],
}

/// Gyro scale factor written by default (deg per count): 1e-8 deg ≈ 3.6e-5″, far below
/// the noise of any IMU, and ±21° per sample of range.
pub const DEFAULT_GYRO_SCALE_DEG: f64 = 1e-8;
/// Accelerometer scale factor written by default (m/s per count): ±21 m/s per sample.
pub const DEFAULT_ACCEL_SCALE_MPS: f64 = 1e-8;

impl ImrHeader {
    /// A little-endian header for increments at `data_rate_hz`, GPS seconds of week,
    /// default scale factors, program name `bearing-transfer`.
    pub fn new(data_rate_hz: f64) -> Self {
        let mut bytes = Box::new([0u8; HEADER_BYTES]);
        bytes[..8].copy_from_slice(MAGIC);
        let mut h = ImrHeader { bytes };
        h.set_f64(OFF_VERSION, 8.80);
        h.set_i32(OFF_DELTA_THETA, 1);
        h.set_i32(OFF_DELTA_VELOCITY, 1);
        h.set_f64(OFF_RATE, data_rate_hz);
        h.set_f64(OFF_GYRO_SF, DEFAULT_GYRO_SCALE_DEG);
        h.set_f64(OFF_ACCEL_SF, DEFAULT_ACCEL_SCALE_MPS);
        h.set_i32(OFF_TIME_TYPE, 2);
        h.set_i32(OFF_TIME_CORRECTION, 2);
        h.set_text(OFF_PROGRAM_NAME, "bearing-transfer");
        h
    }

    /// Parse and check a header.
    pub fn parse(bytes: &[u8; HEADER_BYTES]) -> Result<Self, DecodeError> {
        let h = ImrHeader {
            bytes: Box::new(*bytes),
        };
        let err = |offset: usize, field: &str, expected: &str, found: String| {
            DecodeError::new(DecodeErrorKind::Header, offset as u64, expected, found)
                .in_format(ImuFormat::Imr)
                .in_field(field)
        };
        if &bytes[..8] != MAGIC {
            return Err(err(
                0,
                "szHeader",
                "\"$IMURAW\\0\"",
                hex_preview(&bytes[..8]),
            ));
        }
        if bytes[OFF_ENDIAN] > 1 {
            return Err(err(
                OFF_ENDIAN,
                "bIsIntelOrMotorola",
                "0 (little-endian) or 1 (big-endian)",
                bytes[OFF_ENDIAN].to_string(),
            ));
        }
        for (off, name) in [
            (OFF_DELTA_THETA, "bDeltaTheta"),
            (OFF_DELTA_VELOCITY, "bDeltaVelocity"),
        ] {
            let v = h.i32_at(off);
            if v != 0 && v != 1 {
                return Err(err(off, name, "0 (rates) or 1 (increments)", v.to_string()));
            }
        }
        let rate = h.f64_at(OFF_RATE);
        if !PLAUSIBLE_RATE_HZ.contains(&rate) {
            return Err(err(
                OFF_RATE,
                "dDataRateHz",
                &format!(
                    "a rate from {:.4} to {:e} Hz",
                    PLAUSIBLE_RATE_HZ.start(),
                    PLAUSIBLE_RATE_HZ.end()
                ),
                rate.to_string(),
            ));
        }
        for (off, name) in [
            (OFF_GYRO_SF, "dGyroScaleFactor"),
            (OFF_ACCEL_SF, "dAccelScaleFactor"),
        ] {
            let v = h.f64_at(off);
            if !PLAUSIBLE_SCALE_FACTOR.contains(&v) {
                return Err(err(
                    off,
                    name,
                    &format!(
                        "a scale factor from {:e} to {:e} per count",
                        PLAUSIBLE_SCALE_FACTOR.start(),
                        PLAUSIBLE_SCALE_FACTOR.end()
                    ),
                    v.to_string(),
                ));
            }
        }
        for (off, name, expected) in [
            (
                OFF_TIME_TYPE,
                "iUtcOrGpsTime",
                "0 (unknown), 1 (UTC) or 2 (GPS)",
            ),
            (
                OFF_TIME_CORRECTION,
                "iRcvTimeOrCorrTime",
                "0 (unknown), 1 (receiver time) or 2 (corrected time)",
            ),
        ] {
            let v = h.i32_at(off);
            if !(0..=2).contains(&v) {
                return Err(err(off, name, expected, v.to_string()));
            }
        }
        let bias = h.f64_at(OFF_TIME_BIAS);
        if !bias.is_finite() {
            return Err(err(
                OFF_TIME_BIAS,
                "dTimeTagBias",
                "a finite number",
                bias.to_string(),
            ));
        }
        Ok(h)
    }

    /// The 512 header bytes.
    pub fn bytes(&self) -> &[u8; HEADER_BYTES] {
        &self.bytes
    }

    /// Byte order of every field after byte 8, and of the records.
    pub fn big_endian(&self) -> bool {
        self.bytes[OFF_ENDIAN] == 1
    }
    /// `dDataRateHz` (Hz).
    pub fn data_rate_hz(&self) -> f64 {
        self.f64_at(OFF_RATE)
    }
    /// Gyro counts are angle increments (else rates).
    pub fn gyro_increments(&self) -> bool {
        self.i32_at(OFF_DELTA_THETA) == 1
    }
    /// Accelerometer counts are velocity increments (else accelerations).
    pub fn accel_increments(&self) -> bool {
        self.i32_at(OFF_DELTA_VELOCITY) == 1
    }
    /// `dGyroScaleFactor`: deg (or deg/s) per count.
    pub fn gyro_scale_factor(&self) -> f64 {
        self.f64_at(OFF_GYRO_SF)
    }
    /// `dAccelScaleFactor`: m/s (or m/s²) per count.
    pub fn accel_scale_factor(&self) -> f64 {
        self.f64_at(OFF_ACCEL_SF)
    }
    /// The time base the header declares, and whether it declares one.
    pub fn time_base(&self) -> (TimeBase, bool) {
        match self.i32_at(OFF_TIME_TYPE) {
            1 => (TimeBase::UtcSecondsOfWeek, true),
            2 => (TimeBase::GpsSecondsOfWeek, true),
            // "0 = Unknown, will default to GPS".
            _ => (TimeBase::GpsSecondsOfWeek, false),
        }
    }

    /// Switch the byte order, re-encoding every typed field.
    pub fn set_big_endian(&mut self, big: bool) {
        if big == self.big_endian() {
            return;
        }
        let info = self.info();
        self.bytes[OFF_ENDIAN] = u8::from(big);
        self.set_f64(OFF_VERSION, info.version);
        self.set_i32(
            OFF_DELTA_THETA,
            i32::from(info.gyro_recorded == Recorded::Increments),
        );
        self.set_i32(
            OFF_DELTA_VELOCITY,
            i32::from(info.accel_recorded == Recorded::Increments),
        );
        self.set_f64(OFF_RATE, info.data_rate_hz);
        self.set_f64(OFF_GYRO_SF, info.gyro_scale_factor);
        self.set_f64(OFF_ACCEL_SF, info.accel_scale_factor);
        self.set_i32(OFF_TIME_TYPE, info.utc_or_gps_time);
        self.set_i32(OFF_TIME_CORRECTION, info.receiver_or_corrected_time);
        self.set_f64(OFF_TIME_BIAS, info.time_tag_bias);
        for (i, v) in info.creation_time_fields.iter().enumerate() {
            let b = if big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            };
            self.bytes[OFF_CREATED + 2 * i..OFF_CREATED + 2 * i + 2].copy_from_slice(&b);
        }
        for (i, v) in info.lever_arm_offsets.iter().enumerate() {
            self.set_i32(OFF_LEVER + 4 * i, *v);
        }
    }
    /// Record rates (false) or increments (true) for gyros and accelerometers.
    pub fn set_recorded(&mut self, gyro_increments: bool, accel_increments: bool) {
        self.set_i32(OFF_DELTA_THETA, i32::from(gyro_increments));
        self.set_i32(OFF_DELTA_VELOCITY, i32::from(accel_increments));
    }
    /// `dDataRateHz`.
    pub fn set_data_rate_hz(&mut self, rate_hz: f64) {
        self.set_f64(OFF_RATE, rate_hz);
    }
    /// Scale factors: gyro deg (or deg/s) per count, accel m/s (or m/s²) per count.
    pub fn set_scale_factors(&mut self, gyro: f64, accel: f64) {
        self.set_f64(OFF_GYRO_SF, gyro);
        self.set_f64(OFF_ACCEL_SF, accel);
    }
    /// `iUtcOrGpsTime` from a time base. IMR times are seconds of week; any other time
    /// base (file-relative, since power-up) is written as 0, "unknown", which Inertial
    /// Explorer reads as GPS.
    pub fn set_time_base(&mut self, base: TimeBase) {
        let code = match base {
            TimeBase::GpsSecondsOfWeek => 2,
            TimeBase::UtcSecondsOfWeek => 1,
            _ => 0,
        };
        self.set_i32(OFF_TIME_TYPE, code);
    }
    /// `szImuName` (truncated to 31 bytes).
    pub fn set_imu_name(&mut self, name: &str) {
        self.set_text(OFF_IMU_NAME, name);
    }

    /// All fields in plain form.
    pub fn info(&self) -> ImrHeaderInfo {
        let recorded = |inc: bool| {
            if inc {
                Recorded::Increments
            } else {
                Recorded::Rates
            }
        };
        let mut created = [0i16; 6];
        for (i, c) in created.iter_mut().enumerate() {
            let b = [
                self.bytes[OFF_CREATED + 2 * i],
                self.bytes[OFF_CREATED + 2 * i + 1],
            ];
            *c = if self.big_endian() {
                i16::from_be_bytes(b)
            } else {
                i16::from_le_bytes(b)
            };
        }
        ImrHeaderInfo {
            big_endian: self.big_endian(),
            version: self.f64_at(OFF_VERSION),
            gyro_recorded: recorded(self.gyro_increments()),
            accel_recorded: recorded(self.accel_increments()),
            data_rate_hz: self.data_rate_hz(),
            gyro_scale_factor: self.gyro_scale_factor(),
            accel_scale_factor: self.accel_scale_factor(),
            utc_or_gps_time: self.i32_at(OFF_TIME_TYPE),
            receiver_or_corrected_time: self.i32_at(OFF_TIME_CORRECTION),
            time_tag_bias: self.f64_at(OFF_TIME_BIAS),
            imu_name: self.text_at(OFF_IMU_NAME),
            program_name: self.text_at(OFF_PROGRAM_NAME),
            creation_time_fields: created,
            lever_arm_valid: self.bytes[OFF_LEVER_VALID] != 0,
            lever_arm_offsets: [0, 1, 2].map(|i| self.i32_at(OFF_LEVER + 4 * i)),
        }
    }

    /// Gyro: rad (increments) or rad/s (rates) per count.
    fn gyro_si_per_count(&self) -> f64 {
        self.gyro_scale_factor() * DEG
    }

    fn f64_at(&self, off: usize) -> f64 {
        let b: [u8; 8] = self.bytes[off..off + 8].try_into().expect("8 bytes");
        if self.big_endian() {
            f64::from_be_bytes(b)
        } else {
            f64::from_le_bytes(b)
        }
    }
    fn i32_at(&self, off: usize) -> i32 {
        let b: [u8; 4] = self.bytes[off..off + 4].try_into().expect("4 bytes");
        if self.big_endian() {
            i32::from_be_bytes(b)
        } else {
            i32::from_le_bytes(b)
        }
    }
    fn text_at(&self, off: usize) -> String {
        let field = &self.bytes[off..off + 32];
        let end = field.iter().position(|&b| b == 0).unwrap_or(32);
        String::from_utf8_lossy(&field[..end]).into_owned()
    }
    fn set_f64(&mut self, off: usize, v: f64) {
        let b = if self.big_endian() {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        };
        self.bytes[off..off + 8].copy_from_slice(&b);
    }
    fn set_i32(&mut self, off: usize, v: i32) {
        let b = if self.big_endian() {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        };
        self.bytes[off..off + 4].copy_from_slice(&b);
    }
    fn set_text(&mut self, off: usize, text: &str) {
        let field = &mut self.bytes[off..off + 32];
        field.fill(0);
        let mut n = text.len().min(31);
        while !text.is_char_boundary(n) {
            n -= 1;
        }
        field[..n].copy_from_slice(&text.as_bytes()[..n]);
    }
}

/// Streaming IMR record reader.
pub(crate) struct ImrReader<R> {
    src: ByteSource<R>,
    big_endian: bool,
    gyro_si_per_count: f64,
    accel_si_per_count: f64,
    index: u64,
}

impl<R: Read> ImrReader<R> {
    pub fn open(mut src: ByteSource<R>) -> Result<(Self, ImuMetadata), DecodeError> {
        let n = src
            .fill(HEADER_BYTES)
            .map_err(|e| DecodeError::io(src.offset(), &e).in_format(ImuFormat::Imr))?;
        if n < HEADER_BYTES {
            return Err(DecodeError::new(
                DecodeErrorKind::Truncated,
                n as u64,
                format!("a {HEADER_BYTES}-byte header"),
                format!("end of file after {n} bytes"),
            )
            .in_format(ImuFormat::Imr)
            .in_field("header"));
        }
        let raw: &[u8; HEADER_BYTES] = src.available()[..HEADER_BYTES]
            .try_into()
            .expect("512 bytes");
        let header = ImrHeader::parse(raw)?;
        src.consume(HEADER_BYTES);
        let metadata = metadata_for(&header);
        let reader = ImrReader {
            src,
            big_endian: header.big_endian(),
            gyro_si_per_count: header.gyro_si_per_count(),
            accel_si_per_count: header.accel_scale_factor(),
            index: 0,
        };
        Ok((reader, metadata))
    }

    pub fn bytes_consumed(&self) -> u64 {
        self.src.offset()
    }

    #[inline]
    pub fn next_raw(&mut self) -> Option<Result<RawRecord, DecodeError>> {
        if self.src.available().len() < RECORD_BYTES {
            let offset = self.src.offset();
            match self.src.fill(RECORD_BYTES) {
                Err(e) => return Some(Err(DecodeError::io(offset, &e).in_format(ImuFormat::Imr))),
                Ok(0) => return None,
                Ok(n) if n < RECORD_BYTES => {
                    self.src.consume(n);
                    return Some(Err(DecodeError::new(
                        DecodeErrorKind::Truncated,
                        offset,
                        format!("a {RECORD_BYTES}-byte record"),
                        format!("end of file after {n} bytes"),
                    )
                    .in_format(ImuFormat::Imr)
                    .at_record(self.index)));
                }
                Ok(_) => {}
            }
        }
        let byte_offset = self.src.offset();
        let rec: &[u8; RECORD_BYTES] = self.src.available()[..RECORD_BYTES]
            .try_into()
            .expect("32 bytes");
        let (time_s, counts) = if self.big_endian {
            decode_record::<true>(rec)
        } else {
            decode_record::<false>(rec)
        };
        self.src.consume(RECORD_BYTES);
        self.index += 1;
        let saturated = |c: &[i32]| c.iter().any(|&v| v == i32::MAX || v == i32::MIN);
        let g = self.gyro_si_per_count;
        let a = self.accel_si_per_count;
        Some(Ok(RawRecord {
            time_s,
            gyro: [
                counts[0] as f64 * g,
                counts[1] as f64 * g,
                counts[2] as f64 * g,
            ],
            accel: [
                counts[3] as f64 * a,
                counts[4] as f64 * a,
                counts[5] as f64 * a,
            ],
            temperature_c: None,
            status: RecordStatus {
                gyro_saturated: saturated(&counts[..3]),
                accel_saturated: saturated(&counts[3..]),
            },
            byte_offset,
        }))
    }
}

#[inline(always)]
fn decode_record<const BIG: bool>(rec: &[u8; RECORD_BYTES]) -> (f64, [i32; 6]) {
    let t: [u8; 8] = rec[..8].try_into().expect("8 bytes");
    let time = if BIG {
        f64::from_be_bytes(t)
    } else {
        f64::from_le_bytes(t)
    };
    let mut counts = [0i32; 6];
    for (i, c) in counts.iter_mut().enumerate() {
        let b: [u8; 4] = rec[8 + 4 * i..12 + 4 * i].try_into().expect("4 bytes");
        *c = if BIG {
            i32::from_be_bytes(b)
        } else {
            i32::from_le_bytes(b)
        };
    }
    (time, counts)
}

fn metadata_for(header: &ImrHeader) -> ImuMetadata {
    let info = header.info();
    let (time_base, declared) = header.time_base();
    let g = header.gyro_si_per_count();
    let a = header.accel_scale_factor();
    let gyro_inc = header.gyro_increments();
    let accel_inc = header.accel_increments();
    let as_declared = format!(
        "gyro {} {} per count, accelerometer {} {} per count",
        info.gyro_scale_factor,
        if gyro_inc { "deg" } else { "deg/s" },
        info.accel_scale_factor,
        if accel_inc { "m/s" } else { "m/s^2" },
    );
    ImuMetadata {
        format: ImuFormat::Imr,
        format_detected: true,
        nominal_rate_hz: Some(header.data_rate_hz()),
        rate_source: RateSource::Header,
        time_base,
        time_base_declared: declared,
        gyro_recorded: info.gyro_recorded,
        accel_recorded: info.accel_recorded,
        scale_factors: Some(ScaleFactors {
            gyro_increment_rad_per_count: gyro_inc.then_some([g; 3]),
            gyro_rate_rad_s_per_count: (!gyro_inc).then_some([g; 3]),
            accel_increment_mps_per_count: accel_inc.then_some([a; 3]),
            accel_rate_mps2_per_count: (!accel_inc).then_some([a; 3]),
            as_declared,
        }),
        axis_mapping: AxisMapping::right_forward_up(),
        has_temperature: false,
        header_bytes: HEADER_BYTES as u64,
        details: FormatDetails::Imr(info),
        imr_header: Some(header.clone()),
    }
}

/// Streaming IMR writer: the header first, then one 32-byte record per sample.
///
/// Counts are the increments (or rates, by the header's flags and data rate) divided by
/// the scale factor and rounded to the nearest integer; a value outside the `i32` range
/// or not finite is an error naming the record, never clamped.
pub struct ImrWriter<W: Write> {
    out: BufWriter<W>,
    big_endian: bool,
    mapping: AxisMapping,
    gyro_counts_per_si: f64,
    accel_counts_per_si: f64,
    index: u64,
}

impl<W: Write> ImrWriter<W> {
    /// Write `header` and get ready for records.
    pub fn new(out: W, header: &ImrHeader) -> Result<Self, WriteError> {
        let mut out = BufWriter::with_capacity(super::source::CHUNK_BYTES, out);
        out.write_all(header.bytes())?;
        let rate = header.data_rate_hz();
        // Increment → count: Δ / sf. Rate files: (Δ · rate) / sf.
        let gyro_per = if header.gyro_increments() { 1.0 } else { rate };
        let accel_per = if header.accel_increments() { 1.0 } else { rate };
        Ok(ImrWriter {
            out,
            big_endian: header.big_endian(),
            mapping: AxisMapping::right_forward_up(),
            gyro_counts_per_si: gyro_per / header.gyro_si_per_count(),
            accel_counts_per_si: accel_per / header.accel_scale_factor(),
            index: 0,
        })
    }

    /// Append one sample.
    pub fn write_sample(&mut self, sample: &ImuSample) -> Result<(), WriteError> {
        let g = self.mapping.to_file(&sample.delta_theta_rad);
        let a = self.mapping.to_file(&sample.delta_velocity_mps);
        let mut rec = [0u8; RECORD_BYTES];
        rec[..8].copy_from_slice(&if self.big_endian {
            sample.time_s.to_be_bytes()
        } else {
            sample.time_s.to_le_bytes()
        });
        const NAMES: [&str; 6] = ["gx", "gy", "gz", "ax", "ay", "az"];
        for i in 0..6 {
            let (v, k) = if i < 3 {
                (g[i], self.gyro_counts_per_si)
            } else {
                (a[i - 3], self.accel_counts_per_si)
            };
            let count = to_count(v * k, self.index, NAMES[i])?;
            let b = if self.big_endian {
                count.to_be_bytes()
            } else {
                count.to_le_bytes()
            };
            rec[8 + 4 * i..12 + 4 * i].copy_from_slice(&b);
        }
        self.out.write_all(&rec)?;
        self.index += 1;
        Ok(())
    }

    /// Flush and return the inner writer.
    pub fn finish(self) -> Result<W, WriteError> {
        self.out
            .into_inner()
            .map_err(|e| WriteError::Io(e.into_error().to_string()))
    }
}

#[inline]
fn to_count(scaled: f64, index: u64, field: &'static str) -> Result<i32, WriteError> {
    let r = scaled.round();
    if r.is_finite() && r >= i32::MIN as f64 && r <= i32::MAX as f64 {
        Ok(r as i32)
    } else {
        Err(WriteError::OutOfRange {
            record_index: index,
            field: field.to_string(),
            value: scaled,
            limit: format!("the i32 count range ±{} of IMR", i32::MAX),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_fields_sit_at_the_documented_offsets() {
        let mut h = ImrHeader::new(200.0);
        h.set_imu_name("iMAR iNAV-RQH");
        let b = h.bytes();
        assert_eq!(&b[..8], MAGIC);
        assert_eq!(b[8], 0);
        assert_eq!(f64::from_le_bytes(b[25..33].try_into().unwrap()), 200.0);
        assert_eq!(i32::from_le_bytes(b[17..21].try_into().unwrap()), 1);
        assert_eq!(i32::from_le_bytes(b[49..53].try_into().unwrap()), 2);
        assert_eq!(&b[65..78], b"iMAR iNAV-RQH");
        assert_eq!(&b[101..117], b"bearing-transfer");
        assert_eq!(ImrHeader::parse(b).unwrap(), h);
    }

    #[test]
    fn byte_order_switch_re_encodes_every_field() {
        let mut h = ImrHeader::new(250.0);
        h.set_scale_factors(0.1 / 3600.0, 1e-6);
        let little = h.info();
        h.set_big_endian(true);
        assert_eq!(h.bytes()[8], 1);
        assert_eq!(
            f64::from_be_bytes(h.bytes()[25..33].try_into().unwrap()),
            250.0
        );
        let mut big = h.info();
        assert!(big.big_endian);
        big.big_endian = false;
        assert_eq!(big, little);
    }

    #[test]
    fn bad_header_fields_are_named_with_their_offset() {
        let mut h = ImrHeader::new(100.0);
        h.set_data_rate_hz(-1.0);
        let e = ImrHeader::parse(h.bytes()).unwrap_err();
        assert_eq!(
            (e.byte_offset, e.field.as_deref()),
            (25, Some("dDataRateHz"))
        );
        let mut b = *ImrHeader::new(100.0).bytes();
        b[49] = 7;
        let e = ImrHeader::parse(&b).unwrap_err();
        assert_eq!(
            (e.byte_offset, e.field.as_deref()),
            (49, Some("iUtcOrGpsTime"))
        );
        b[0] = b'#';
        assert_eq!(ImrHeader::parse(&b).unwrap_err().byte_offset, 0);
    }

    #[test]
    fn absurd_but_finite_header_values_are_refused() {
        for rate in [1e300, 1e-300, 1e7] {
            let mut h = ImrHeader::new(100.0);
            h.set_data_rate_hz(rate);
            let e = ImrHeader::parse(h.bytes()).unwrap_err();
            assert_eq!(
                (e.byte_offset, e.field.as_deref()),
                (25, Some("dDataRateHz"))
            );
        }
        for (gyro, accel, offset, field) in [
            (1e300, 1e-8, 33, "dGyroScaleFactor"),
            (1e-8, 1e300, 41, "dAccelScaleFactor"),
            (1e-300, 1e-8, 33, "dGyroScaleFactor"),
        ] {
            let mut h = ImrHeader::new(100.0);
            h.set_scale_factors(gyro, accel);
            let e = ImrHeader::parse(h.bytes()).unwrap_err();
            assert_eq!((e.byte_offset, e.field.as_deref()), (offset, Some(field)));
        }
        // The simulator's and the real recordings' values pass.
        let mut h = ImrHeader::new(200.0);
        h.set_scale_factors(1e-9, 1e-9);
        assert!(ImrHeader::parse(h.bytes()).is_ok());
    }

    #[test]
    fn out_of_range_counts_are_errors() {
        let h = ImrHeader::new(100.0);
        let mut w = ImrWriter::new(Vec::new(), &h).unwrap();
        let s = ImuSample {
            time_s: 0.0,
            delta_theta_rad: nalgebra::Vector3::new(1.0, 0.0, 0.0),
            delta_velocity_mps: nalgebra::Vector3::zeros(),
            temperature_c: None,
        };
        // 1 rad = 57.3° > 21.47° of range.
        let e = w.write_sample(&s).unwrap_err();
        assert!(
            matches!(e, WriteError::OutOfRange { record_index: 0, ref field, .. } if field == "gy")
        );
    }
}
