//! The fault suite: the real binary, killed with SIGKILL mid-upload and mid-job, on a file
//! system filled to the brim, fed a gigabyte of zeros, and held by slow and stalled clients.
//!
//! The full-disk test mounts a tmpfs and so needs root; it says why and passes where it
//! cannot run, unless `BEARING_TRANSFER_FAULT_TESTS=require` (as `.ci/run` sets), where it
//! fails instead.

mod full_disk;
mod kill_loop;
mod oversized_csv;
mod slow_clients;
mod support;
