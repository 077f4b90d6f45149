//! Keeping the face's DDS sockets to the interface the cell file names. RustDDS binds its
//! unicast and multicast listeners to the wildcard address whatever the participant's
//! networks (`with_only_networks` decides only what it advertises and where it sends), so
//! anyone who reaches any of the host's addresses could send it RTPS. Once the participant
//! exists, every IPv4 UDP socket of this process bound to the wildcard address is bound to
//! the device that carries the interface (`SO_BINDTODEVICE`): the kernel then delivers to it
//! only what arrives on that device, and a datagram from elsewhere finds the port closed.
//! The face has no UDP sockets of its own, and looks again every few seconds for one RustDDS
//! might open later (none in 0.15).

use std::ffi::CStr;
use std::net::Ipv4Addr;

use anyhow::{Context as _, bail};

/// The name of the device that carries `address` (`lo` for 127.0.0.1).
pub fn device_of(address: Ipv4Addr) -> anyhow::Result<String> {
    let mut list: *mut libc::ifaddrs = std::ptr::null_mut();
    // SAFETY: getifaddrs fills `list` with a list that freeifaddrs releases below.
    if unsafe { libc::getifaddrs(&mut list) } != 0 {
        return Err(std::io::Error::last_os_error()).context("listing the host's interfaces");
    }
    let mut found = None;
    let mut entry = list;
    while !entry.is_null() {
        // SAFETY: `entry` is a node of the list getifaddrs made, not yet freed.
        let e = unsafe { &*entry };
        if !e.ifa_addr.is_null()
            // SAFETY: a non-null ifa_addr points at a sockaddr of its family.
            && i32::from(unsafe { (*e.ifa_addr).sa_family }) == libc::AF_INET
        {
            // SAFETY: an AF_INET address is a sockaddr_in.
            let sin = unsafe { &*(e.ifa_addr as *const libc::sockaddr_in) };
            if Ipv4Addr::from(u32::from_be(sin.sin_addr.s_addr)) == address {
                // SAFETY: ifa_name is a NUL-terminated name.
                found = Some(
                    unsafe { CStr::from_ptr(e.ifa_name) }
                        .to_string_lossy()
                        .into_owned(),
                );
                break;
            }
        }
        entry = e.ifa_next;
    }
    // SAFETY: `list` came from getifaddrs and is freed once.
    unsafe { libc::freeifaddrs(list) };
    found.with_context(|| {
        format!(
            "no interface of this host has the address {address} ([ros] interface in the cell file)"
        )
    })
}

/// A UDP socket of this process: its descriptor and port, and whether it is bound to the
/// wildcard address with no device.
#[derive(Debug, Clone, Copy)]
pub struct UdpSocket {
    pub fd: i32,
    pub port: u16,
    pub open_to_all: bool,
}

/// This process's IPv4 UDP sockets.
pub fn udp_sockets() -> anyhow::Result<Vec<UdpSocket>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc/self/fd").context("reading /proc/self/fd")? {
        let Some(fd) = entry
            .ok()
            .and_then(|e| e.file_name().to_str().and_then(|n| n.parse::<i32>().ok()))
        else {
            continue;
        };
        if int_option(fd, libc::SO_DOMAIN) != Some(libc::AF_INET)
            || int_option(fd, libc::SO_TYPE) != Some(libc::SOCK_DGRAM)
        {
            continue;
        }
        // SAFETY: zeroed sockaddr_in is a valid out-parameter of its size.
        let mut sin: libc::sockaddr_in = unsafe { std::mem::zeroed() };
        let mut len = std::mem::size_of::<libc::sockaddr_in>() as libc::socklen_t;
        // SAFETY: `sin` and `len` describe a buffer of the right size for an AF_INET socket.
        let named =
            unsafe { libc::getsockname(fd, (&mut sin as *mut libc::sockaddr_in).cast(), &mut len) };
        if named != 0 {
            continue;
        }
        let mut device = [0u8; libc::IFNAMSIZ];
        let mut device_len = device.len() as libc::socklen_t;
        // SAFETY: `device` is a buffer of `device_len` bytes.
        let got = unsafe {
            libc::getsockopt(
                fd,
                libc::SOL_SOCKET,
                libc::SO_BINDTODEVICE,
                device.as_mut_ptr().cast(),
                &mut device_len,
            )
        };
        let has_device = got == 0 && device_len > 0 && device[0] != 0;
        out.push(UdpSocket {
            fd,
            port: u16::from_be(sin.sin_port),
            open_to_all: sin.sin_addr.s_addr == 0 && !has_device,
        });
    }
    Ok(out)
}

/// The sockets still open to every interface.
pub fn wildcard_sockets() -> anyhow::Result<Vec<UdpSocket>> {
    Ok(udp_sockets()?
        .into_iter()
        .filter(|s| s.open_to_all)
        .collect())
}

/// Binds every wildcard UDP socket of this process to `device`; returns their ports.
pub fn keep_to(device: &str) -> anyhow::Result<Vec<u16>> {
    let name = std::ffi::CString::new(device).context("a device name with a NUL")?;
    let mut ports = Vec::new();
    for s in wildcard_sockets()? {
        let bytes = name.as_bytes_with_nul();
        // SAFETY: `bytes` is a NUL-terminated name of its length.
        let set = unsafe {
            libc::setsockopt(
                s.fd,
                libc::SOL_SOCKET,
                libc::SO_BINDTODEVICE,
                bytes.as_ptr().cast(),
                bytes.len() as libc::socklen_t,
            )
        };
        if set != 0 {
            let e = std::io::Error::last_os_error();
            bail!(
                "cannot keep the DDS socket on port {} to {device} (SO_BINDTODEVICE): {e}; the face would take RTPS from every interface, so it does not start",
                s.port
            );
        }
        ports.push(s.port);
    }
    ports.sort_unstable();
    Ok(ports)
}

fn int_option(fd: i32, option: i32) -> Option<i32> {
    let mut value: i32 = 0;
    let mut len = std::mem::size_of::<i32>() as libc::socklen_t;
    // SAFETY: `value` is an int-sized out-parameter.
    let got = unsafe {
        libc::getsockopt(
            fd,
            libc::SOL_SOCKET,
            option,
            (&mut value as *mut i32).cast(),
            &mut len,
        )
    };
    (got == 0).then_some(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wildcard_socket_is_kept_to_the_loopback_and_then_takes_nothing_from_elsewhere() {
        let device = device_of(Ipv4Addr::LOCALHOST).unwrap();
        let open = std::net::UdpSocket::bind("0.0.0.0:0").unwrap();
        let port = open.local_addr().unwrap().port();
        assert!(
            wildcard_sockets().unwrap().iter().any(|s| s.port == port),
            "a fresh wildcard socket is open to all"
        );
        let kept = keep_to(&device).unwrap();
        assert!(kept.contains(&port), "{kept:?}");
        assert!(
            !wildcard_sockets().unwrap().iter().any(|s| s.port == port),
            "kept to {device}"
        );
        // Still reachable over the loopback it is kept to.
        let sender = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        sender.send_to(b"hello", ("127.0.0.1", port)).unwrap();
        open.set_read_timeout(Some(std::time::Duration::from_secs(2)))
            .unwrap();
        let mut buf = [0u8; 16];
        assert_eq!(open.recv(&mut buf).unwrap(), 5);
        assert!(device_of(Ipv4Addr::new(192, 0, 2, 77)).is_err());
    }
}
