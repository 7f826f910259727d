//! Pseudo-terminal pairs: the emulator keeps the master side and hands out
//! the slave's path, which a program opens as it would a serial port.

use std::fs::OpenOptions;
use std::io::{self, Read, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::time::Duration;

use nix::fcntl::{fcntl, FcntlArg, OFlag};
use nix::poll::{poll, PollFd, PollFlags};
use nix::pty::{grantpt, posix_openpt, ptsname_r, unlockpt, PtyMaster};
use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};

/// One pseudo-terminal: the master side, non-blocking, and the slave's path.
///
/// The slave is set to raw mode once and closed: the emulator does not hold
/// it, so that when the last program using it ends, even killed, the
/// terminal is released (an exclusive open, `TIOCEXCL`, ends with it) and
/// the next program can open it. While no program has it open, what the
/// master writes is dropped and reads find nothing.
pub struct Pty {
    master: PtyMaster,
    path: String,
}

impl std::fmt::Debug for Pty {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pty").field("path", &self.path).finish()
    }
}

fn errno(what: &str, e: nix::errno::Errno) -> io::Error {
    io::Error::other(format!("{what}: {e}"))
}

impl Pty {
    /// Opens a new pseudo-terminal pair.
    ///
    /// # Errors
    /// The system has no free pseudo-terminal, or refuses to set it up.
    pub fn open() -> io::Result<Self> {
        let master =
            posix_openpt(OFlag::O_RDWR | OFlag::O_NOCTTY).map_err(|e| errno("posix_openpt", e))?;
        grantpt(&master).map_err(|e| errno("grantpt", e))?;
        unlockpt(&master).map_err(|e| errno("unlockpt", e))?;
        let path = ptsname_r(&master).map_err(|e| errno("ptsname", e))?;
        let slave = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc_o_noctty())
            .open(&path)
            .map_err(|e| io::Error::new(e.kind(), format!("opening {path}: {e}")))?;
        let mut termios =
            tcgetattr(slave.as_raw_fd()).map_err(|e| errno(&format!("tcgetattr {path}"), e))?;
        cfmakeraw(&mut termios);
        tcsetattr(slave.as_raw_fd(), SetArg::TCSANOW, &termios)
            .map_err(|e| errno(&format!("tcsetattr {path}"), e))?;
        fcntl(master.as_raw_fd(), FcntlArg::F_SETFL(OFlag::O_NONBLOCK))
            .map_err(|e| errno("fcntl O_NONBLOCK", e))?;
        drop(slave);
        Ok(Self { master, path })
    }

    /// The slave's device path, e.g. `/dev/pts/5`.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Waits at most `timeout` for bytes to read on the master side; true
    /// when some are there. With no program on the slave side (a hang-up),
    /// it sleeps the whole `timeout` and returns false.
    ///
    /// # Errors
    /// `poll` failed.
    pub fn wait_readable(&self, timeout: Duration) -> io::Result<bool> {
        let start = std::time::Instant::now();
        let ms = i32::try_from(timeout.as_millis().max(1)).unwrap_or(i32::MAX);
        let mut fds = [PollFd::new(self.master.as_raw_fd(), PollFlags::POLLIN)];
        let readable = match poll(&mut fds, ms) {
            Ok(0) => false,
            Ok(_) => fds[0]
                .revents()
                .is_some_and(|r| r.contains(PollFlags::POLLIN)),
            Err(nix::errno::Errno::EINTR) => false,
            Err(e) => return Err(errno("poll", e)),
        };
        if !readable {
            // why: a hang-up makes poll return at once; do not spin.
            std::thread::sleep(timeout.saturating_sub(start.elapsed()));
        }
        Ok(readable)
    }

    /// Reads what the master side has without waiting (`Ok(0)` for nothing).
    ///
    /// # Errors
    /// The read failed otherwise.
    pub fn read_available(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self.master.read(buf) {
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
                ) =>
            {
                Ok(0)
            }
            // why: EIO means no program has the slave open right now.
            Err(e) if e.raw_os_error() == Some(nix::libc::EIO) => Ok(0),
            Err(e) => Err(e),
        }
    }

    /// Writes as much of `bytes` as the slave's input queue takes now;
    /// returns how many bytes went (0 when the queue is full: nobody reads).
    ///
    /// # Errors
    /// The write failed otherwise.
    pub fn write_available(&mut self, bytes: &[u8]) -> io::Result<usize> {
        let mut sent = 0;
        while sent < bytes.len() {
            match self.master.write(&bytes[sent..]) {
                Ok(0) => break,
                Ok(n) => sent += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                Err(e) if e.raw_os_error() == Some(nix::libc::EIO) => break,
                Err(e) => return Err(e),
            }
        }
        Ok(sent)
    }
}

fn libc_o_noctty() -> i32 {
    nix::libc::O_NOCTTY
}
