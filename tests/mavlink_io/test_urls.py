import pytest

from companion.errors import InputError
from companion.mavlink_io.errors import UrlError
from companion.mavlink_io.urls import parse_url

GOOD = [
    ("udp://:14540", "udpin", "0.0.0.0", 14540, "udpin://0.0.0.0:14540"),
    ("udp://0.0.0.0:14540", "udpin", "0.0.0.0", 14540, "udpin://0.0.0.0:14540"),
    ("udpin://127.0.0.1:14541", "udpin", "127.0.0.1", 14541, "udpin://127.0.0.1:14541"),
    ("udpin://:0", "udpin", "0.0.0.0", 0, "udpin://0.0.0.0:0"),
    ("udpout://127.0.0.1:14580", "udpout", "127.0.0.1", 14580, "udpout://127.0.0.1:14580"),
    ("tcp://localhost:5760", "tcpout", "localhost", 5760, "tcpout://localhost:5760"),
    ("tcpin://0.0.0.0:5760", "tcpin", "0.0.0.0", 5760, "tcpin://0.0.0.0:5760"),
    ("udpin:0.0.0.0:14540", "udpin", "0.0.0.0", 14540, "udpin://0.0.0.0:14540"),
    ("udpout:127.0.0.1:14580", "udpout", "127.0.0.1", 14580, "udpout://127.0.0.1:14580"),
    ("udp:127.0.0.1:14550", "udpin", "127.0.0.1", 14550, "udpin://127.0.0.1:14550"),
    ("tcp:my-host.local:5760", "tcpout", "my-host.local", 5760, "tcpout://my-host.local:5760"),
    ("udpout://[::1]:14580", "udpout", "::1", 14580, "udpout://[::1]:14580"),
    ("  UDPIN://:14540 ", "udpin", "0.0.0.0", 14540, "udpin://0.0.0.0:14540"),
]


@pytest.mark.parametrize("text,kind,host,port,mavsdk", GOOD)
def test_network_urls(text, kind, host, port, mavsdk):
    url = parse_url(text)
    assert (url.kind, url.host, url.port) == (kind, host, port)
    assert url.mavsdk_url() == mavsdk
    assert url.text == text


@pytest.mark.parametrize("text,device,baud", [
    ("serial:///dev/ttyUSB0:57600", "/dev/ttyUSB0", 57600),
    ("serial:///dev/serial/by-id/usb-PX4_FMU:921600", "/dev/serial/by-id/usb-PX4_FMU", 921600),
    ("/dev/ttyACM0,57600", "/dev/ttyACM0", 57600),
    ("/dev/ttyACM0,115200", "/dev/ttyACM0", 115200),
    ("/dev/ttyACM0", "/dev/ttyACM0", 57600),
])
def test_serial_urls(text, device, baud):
    url = parse_url(text)
    assert (url.kind, url.device, url.baud) == ("serial", device, baud)
    assert url.mavsdk_url() == f"serial://{device}:{baud}"


@pytest.mark.parametrize("text,problem", [
    ("", "empty"),
    ("   ", "empty"),
    ("udp://:99999", "outside"),
    ("udp://:-1", "not a number"),
    ("udp://:abc", "not a number"),
    ("udp://127.0.0.1", "missing ':PORT'"),
    ("udp://127.0.0.1:", "missing port"),
    ("udpout://:14580", "missing host"),
    ("udpout://0.0.0.0:14580", "wildcard"),
    ("udpout://127.0.0.1:0", "outside 1..65535"),
    ("udp://300.1.1.1:14540", "not a valid IPv4"),
    ("udp://bad_host!:14540", "not a valid host"),
    ("udp://:14540/path", "unexpected path"),
    ("udp://[::1:14540", "unterminated IPv6"),
    ("udp://fe80::1:14540", "too many ':'"),
    ("http://example.com:80", "unknown scheme 'http'"),
    ("serial://ttyUSB0:57600", "absolute path"),
    ("serial:///dev/ttyUSB0", "DEVICE:BAUD"),
    ("serial:///dev/ttyUSB0:fast", "not a number"),
    ("serial:///dev/ttyUSB0:12345", "not a standard rate"),
    ("/dev/ttyUSB0,", "missing baud"),
    ("/dev/ttyUSB0,fast", "not a number"),
    ("14540", "not a MAVLink URL"),
    ("udp://:1\x00", "control characters"),
])
def test_bad_urls_name_url_and_problem(text, problem):
    with pytest.raises(UrlError) as err:
        parse_url(text)
    assert isinstance(err.value, InputError)
    assert repr(text) in str(err.value)
    assert problem in str(err.value)


def test_non_string_url():
    with pytest.raises(UrlError, match="expected a string"):
        parse_url(14540)  # type: ignore[arg-type]
