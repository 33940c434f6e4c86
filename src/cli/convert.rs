//! `bearing-transfer convert --from F --to G IN OUT [--start S --end S]`: convert an IMU
//! recording, optionally cutting a time window.

use super::progress::ByteProgress;
use crate::imu::xio::XioLayout;
use crate::imu::{
    DecodeOptions, ImuDecoder, ImuFormat, OutputFormat, TimeWindow, WriterOptions, convert,
    create_writer,
};
use anyhow::{Context, bail};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Decode IN and write OUT in another format, in one streaming pass.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Input format (default: recognised from the first bytes): imr, ixcom, psins,
    /// kf-gins, csv, xio.
    #[arg(long, value_name = "F")]
    from: Option<ImuFormat>,
    /// Output format: imr, kingspad-bin, kingspad-ascii, csv, kf-gins.
    #[arg(long, value_name = "G")]
    to: OutputFormat,
    /// Input file.
    input: PathBuf,
    /// Output file (`-` for stdout).
    output: PathBuf,
    /// First time kept, in seconds of the input's time base (inclusive).
    #[arg(long, value_name = "S")]
    start: Option<f64>,
    /// Last time kept, in seconds of the input's time base (inclusive).
    #[arg(long, value_name = "S")]
    end: Option<f64>,
    /// Nominal sample rate in Hz, overriding the header's or the estimated one.
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    /// Layout description of XIO logs (JSON, see the `imu::xio` documentation); needed
    /// for XIO files.
    #[arg(long, value_name = "FILE")]
    layout: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if let (Some(s), Some(e)) = (args.start, args.end)
        && s > e
    {
        bail!("--start {s} is after --end {e}");
    }
    let options = DecodeOptions {
        format: args.from,
        nominal_rate_hz: args.rate,
        xio_layout: super::convert::read_layout(args.layout.as_deref())?,
    };
    let file = std::fs::File::open(&args.input)
        .with_context(|| format!("opening {}", args.input.display()))?;
    let total = file.metadata().ok().map(|m| m.len());
    let mut decoder = ImuDecoder::open(file, &options)
        .with_context(|| format!("reading {}", args.input.display()))?;
    let to_stdout = args.output == Path::new("-");
    let out: Box<dyn Write> = if to_stdout {
        Box::new(std::io::stdout().lock())
    } else {
        Box::new(
            std::fs::File::create(&args.output)
                .with_context(|| format!("creating {}", args.output.display()))?,
        )
    };
    let writer_options = WriterOptions {
        window: TimeWindow {
            start_s: args.start,
            end_s: args.end,
        },
        imr_header: None,
    };
    let writer = create_writer(args.to, out, decoder.metadata(), &writer_options)?;
    let bar = ByteProgress::new(total, "converting");
    let report = convert(&mut decoder, writer, 4 << 20, &mut |p| bar.update(p));
    bar.finish();
    let report = report.with_context(|| {
        format!(
            "converting {} to {}",
            args.input.display(),
            args.output.display()
        )
    })?;
    let windowed = args.start.is_some() || args.end.is_some();
    if windowed && report.samples_written == 0 && report.samples_read > 0 {
        // Nothing inside the window: a mistyped window, not an empty result to keep.
        if !to_stdout {
            let _ = std::fs::remove_file(&args.output);
        }
        let (first, last) = report.span_s.unwrap_or((f64::NAN, f64::NAN));
        let bound = |b: Option<f64>| b.map_or("…".to_owned(), |s| format!("{s} s"));
        bail!(
            "the window {} to {} holds no sample of {}: the recording spans {first} s to \
             {last} s ({} samples); nothing was written",
            bound(args.start),
            bound(args.end),
            args.input.display(),
            report.samples_read
        );
    }
    eprintln!(
        "{} samples read, {} written to {}",
        report.samples_read,
        report.samples_written,
        args.output.display()
    );
    Ok(())
}

/// The XIO layout description in `path`, if one is given.
pub(super) fn read_layout(path: Option<&Path>) -> anyhow::Result<Option<XioLayout>> {
    let Some(path) = path else { return Ok(None) };
    let text = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let layout =
        XioLayout::from_json(&text).with_context(|| format!("layout {}", path.display()))?;
    Ok(Some(layout))
}
