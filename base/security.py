"""Who may say, answer and hear what on the bus: a team's certificates, Zenoh TLS with mutual
authentication, and the access rules derived from the topic table (`base.messages.TOPICS`).

Every process has its own certificate, signed by the team's CA, whose common name is the
process's name (`coordinator`, `world`, `camera`, `recorder`, `launcher`, `router`, or a robot's
id). With TLS on, a session accepts only TLS links from holders of a certificate of the same CA
(mutual TLS), and its access rules (Zenoh's ACL, keyed by those common names) take in, under the
run's namespace, each key's traffic only from that key's owner: puts and deletes, queryables
and replies, liveliness tokens. Subscribing and asking are open to every member; the router
owns everything, for it forwards the others' traffic (and applies these rules itself); a name
outside the team (or a session with no certificate of the team's CA) hears nothing and is
heard by no one. The model, and what a stolen certificate can do: docs/security.md.

`access_rules` is pure; `make_certs` writes the files it makes.
"""

from __future__ import annotations

import datetime
import ipaddress
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from base.errors import InputError
from base.messages import TOPICS

#: The role of every fixed process name; any other name in a team is a robot (role "agent").
SERVICES = {
    "coordinator": "coordinator",
    "world": "world",
    "camera": "world",
    "recorder": "recorder",
    "launcher": "launcher",
    "router": "router",
    "bridge": "bridge",
}


def owned(role: str, traffic: str, coordination: str = "coordinator") -> list[str]:
    """The keys of the topic table (`base.messages.TOPICS`) of one traffic ("put", "query",
    "token") that a role owns, as key suffixes under the namespace (`{me}`: the owner's own
    name); the router owns everything, for it forwards what every other role says."""
    if role == "router":
        return ["**"]
    auction = coordination == "auction"
    keys = []
    for topic in TOPICS:
        if topic.traffic != traffic:
            continue
        if topic.says == "everyone":  # each process its own `<key>/<name>`
            keys.append(topic.key.replace("*", "{me}"))
        elif topic.says == role or (role == "agent" and auction and topic.auction):
            own = role == "agent"  # an agent owns only its own robot's keys
            keys.append(topic.key.replace("robot/*/", "robot/{me}/") if own else topic.key)
    return keys


def says(role: str, coordination: str = "coordinator") -> list[str]:
    """What a role may put (and delete)."""
    return owned(role, "put", coordination)


def serves(role: str, coordination: str = "coordinator") -> list[str]:
    """What a role may answer: declare a queryable on, and reply on."""
    return owned(role, "query", coordination)


#: What any team member may do on any key of the run: subscribe and ask.
OPEN = ["declare_subscriber", "query", "declare_liveliness_subscriber", "liveliness_query"]
#: What may be sent to any team member: the rules on the way in say who may say it.
HEAR = ["put", "delete", "liveliness_token", "declare_queryable", "reply"]
CA = "ca"


def role_of(name: str) -> str:
    """A process's role by its name: `router2`, `router3` … are routers too."""
    return SERVICES.get(name.rstrip("0123456789") if name.startswith("router") else name, "agent")


def router_names(count: int) -> list[str]:
    """The names of the routers a launch starts: `router`, then `router2` …"""
    return ["router", *(f"router{i}" for i in range(2, count + 1))]


def team_names(
    robots: list[str],
    *,
    camera: bool = False,
    recorder: bool = True,
    routers: int = 1,
    bridge: bool = False,
) -> list[str]:
    """Every process name a launch needs a certificate for."""
    names = ["launcher", "world", "coordinator", *router_names(routers)]
    names += ["camera"] if camera else []
    names += ["bridge"] if bridge else []
    names += ["recorder"] if recorder else []
    return names + list(robots)


def access_rules(namespace: str, team: list[str], coordination: str = "coordinator") -> dict:
    """Zenoh's `access_control` block for a run: deny by default; every member may subscribe,
    ask and be sent anything; on the way in, each member's puts, answers and liveliness token
    only on the keys it owns (the topic table, through `owned`)."""
    ns = namespace.rstrip("/")
    everything = [f"{ns}/**"]
    rules: list[dict] = [
        {"id": "hear", "permission": "allow", "flows": ["egress"], "messages": HEAR},
        {"id": "open", "permission": "allow", "flows": ["ingress", "egress"], "messages": OPEN},
    ]
    for rule in rules:
        rule["key_exprs"] = everything
    subjects: list[dict] = []
    policies: list[dict] = [{"rules": ["hear", "open"], "subjects": list(team)}]
    for name in team:
        role = role_of(name)
        mine = {
            "say": (["put", "delete"], says(role, coordination)),
            "answer": (["declare_queryable", "reply"], serves(role, coordination)),
            "alive": (["liveliness_token"], owned(role, "token", coordination)),
        }
        ids = []
        for what, (messages, keys) in mine.items():
            if not keys:
                continue
            ids.append(f"{what}-{name}")
            rules.append(
                {
                    "id": ids[-1],
                    "permission": "allow",
                    "flows": ["ingress"],
                    "messages": messages,
                    "key_exprs": sorted({f"{ns}/{k.format(me=name)}" for k in keys}),
                }
            )
        subjects.append({"id": name, "cert_common_names": [name]})
        policies.append({"rules": ids, "subjects": [name]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


@dataclass(frozen=True)
class Security:
    """One process's credentials and the run's team: what its bus session needs for TLS + ACL."""

    certs: Path
    me: str
    team: list[str]
    coordination: str = "coordinator"
    acl: bool = True

    def tls(self) -> dict:
        """Zenoh's `transport/link/tls` block: this process's key pair, the team's CA, mTLS.
        Names are not checked against addresses (peers meet on ephemeral ports of any host):
        a peer is trusted for its CA signature, and heard for its common name."""
        cert, key = self.certs / f"{self.me}.pem", self.certs / f"{self.me}.key"
        return {
            "root_ca_certificate": str(self.certs / f"{CA}.pem"),
            "listen_certificate": str(cert),
            "listen_private_key": str(key),
            "connect_certificate": str(cert),
            "connect_private_key": str(key),
            "enable_mtls": True,
            "verify_name_on_connect": False,
        }

    def to_json(self, path: Path) -> None:
        body = {"certs": str(self.certs), "team": self.team, "coordination": self.coordination}
        path.write_text(json.dumps({**body, "acl": self.acl}, indent=1) + "\n")

    @staticmethod
    def load(path: str | Path, me: str) -> Security:
        """The run's security file (written by the launcher), seen from process `me`."""
        try:
            data = json.loads(Path(path).read_text())
            security = Security(
                Path(data["certs"]), me, list(data["team"]), data["coordination"], data["acl"]
            )
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise InputError(f"{path}: not a security file: {err}") from err
        security.check()
        return security

    def check(self) -> None:
        """Refuse, with one line, credentials that are missing for this process."""
        if self.me not in self.team:
            raise InputError(f"{self.me!r} is not in the team of {self.certs}")
        for name in (f"{CA}.pem", f"{self.me}.pem", f"{self.me}.key"):
            if not (self.certs / name).is_file():
                raise InputError(f"{self.certs}: no {name} (make them with `seeingeye certs`)")
        now = datetime.datetime.now(datetime.UTC)
        for name in (f"{CA}.pem", f"{self.me}.pem"):
            try:
                until = expiry(self.certs / name)
            except ValueError as err:
                raise InputError(f"{self.certs / name}: not a PEM certificate ({err})") from err
            if until <= now:
                raise InputError(
                    f"{self.certs / name} expired on {until:%Y-%m-%d %H:%M} UTC: "
                    "make new ones with `seeingeye certs`"
                )


def from_arg(path: str | None, me: str) -> Security | None:
    """A process's `--security FILE` option: None (plain TCP) when it was not given."""
    return None if path is None else Security.load(path, me)


def missing_certs(folder: Path, names: list[str]) -> list[str]:
    """The names (and the CA) a certificate folder lacks a certificate or a key for, once
    each."""
    no_cert = [n for n in [CA, *names] if not (folder / f"{n}.pem").is_file()]
    return no_cert + [n for n in names if n not in no_cert and not (folder / f"{n}.key").is_file()]


def make_certs(
    folder: Path, names: list[str], *, days: int = 365, addresses: Sequence[str] = ()
) -> list[Path]:
    """A CA (kept if the folder has one) and, for every name, a P-256 key and a certificate with
    that common name, for both ends of a link; keys are written readable by their owner only.
    A certificate lasts `days`, or until a kept CA expires if that is sooner (an expired CA is
    refused). Returns the files written."""
    folder.mkdir(parents=True, exist_ok=True)
    now = datetime.datetime.now(datetime.UTC)
    written: list[Path] = []
    ca_cert, ca_key = _team_ca(folder, now, days, written)
    until = min(now + datetime.timedelta(days=days), ca_cert.not_valid_after_utc)
    alt = _alt_names(addresses)
    for name in names:
        key, cert = _member(name, ca_cert, ca_key, now, until, alt)
        _save_key(key, folder / f"{name}.key", written)
        _save_cert(cert, folder / f"{name}.pem", written)
    return written


def expiry(path: Path) -> datetime.datetime:
    """When the certificate in `path` stops being valid (UTC)."""
    from cryptography import x509

    return x509.load_pem_x509_certificate(path.read_bytes()).not_valid_after_utc


def _subject(name: str):  # -> x509.Name
    from cryptography import x509
    from cryptography.x509.oid import NameOID

    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)])


def _save_key(key, path: Path, written: list[Path]) -> None:
    from cryptography.hazmat.primitives import serialization

    pem = key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as out:
        out.write(pem)
    written.append(path)


def _save_cert(cert, path: Path, written: list[Path]) -> None:
    from cryptography.hazmat.primitives import serialization

    path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    written.append(path)


def _team_ca(folder: Path, now: datetime.datetime, days: int, written: list[Path]):
    """The folder's CA (certificate, key), kept when it is there and still valid, else new."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec

    ca_pem, ca_key_file = folder / f"{CA}.pem", folder / f"{CA}.key"
    if ca_pem.is_file() and ca_key_file.is_file():
        ca_cert = x509.load_pem_x509_certificate(ca_pem.read_bytes())
        ca_key = serialization.load_pem_private_key(ca_key_file.read_bytes(), password=None)
        if not isinstance(ca_key, ec.EllipticCurvePrivateKey):
            raise InputError(f"{ca_key_file}: not an EC key made by `seeingeye certs`")
        if ca_cert.not_valid_after_utc <= now:
            raise InputError(
                f"{ca_pem}: the team's CA expired on {ca_cert.not_valid_after_utc:%Y-%m-%d}: "
                "make a new team in an empty folder"
            )
        return ca_cert, ca_key
    ca_key = ec.generate_private_key(ec.SECP256R1())
    usage = x509.KeyUsage(
        digital_signature=True,
        key_cert_sign=True,
        crl_sign=True,
        content_commitment=False,
        key_encipherment=False,
        data_encipherment=False,
        key_agreement=False,
        encipher_only=False,
        decipher_only=False,
    )
    ca_cert = (
        x509.CertificateBuilder()
        .subject_name(_subject("seeingeye team CA"))
        .issuer_name(_subject("seeingeye team CA"))
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(usage, critical=True)
        .sign(ca_key, hashes.SHA256())
    )
    _save_key(ca_key, ca_key_file, written)
    _save_cert(ca_cert, ca_pem, written)
    return ca_cert, ca_key


def _alt_names(addresses: Sequence[str]) -> list:
    """localhost, 127.0.0.1 and the hosts' addresses (or names), for a certificate's SAN."""
    from cryptography import x509

    alt: list[x509.GeneralName] = [x509.DNSName("localhost")]
    for address in ["127.0.0.1", *addresses]:
        try:
            alt.append(x509.IPAddress(ipaddress.ip_address(address)))
        except ValueError:  # a host's name
            alt.append(x509.DNSName(address))
    return alt


def _member(name: str, ca_cert, ca_key, now: datetime.datetime, until: datetime.datetime, alt):
    """A member's key and its certificate, signed by the team's CA, valid until `until`."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID

    key = ec.generate_private_key(ec.SECP256R1())
    usage = x509.ExtendedKeyUsage(
        [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]
    )
    cert = (
        x509.CertificateBuilder()
        .subject_name(_subject(name))
        .issuer_name(ca_cert.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(until)
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(usage, critical=False)
        .add_extension(x509.SubjectAlternativeName(alt), critical=False)
        .sign(ca_key, hashes.SHA256())
    )
    return key, cert
