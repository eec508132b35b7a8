"""Who may say what on the bus: a team's certificates, Zenoh TLS with mutual authentication, and
the access rules that let only the coordinator command and only each agent report.

Every process has its own certificate, signed by the team's CA, whose common name is the
process's name (`coordinator`, `world`, `camera`, `recorder`, `launcher`, `router`, or a robot's
id). With TLS on, a session accepts only TLS links from holders of a certificate of the same CA
(mutual TLS), and its access rules (Zenoh's ACL, keyed by those common names) accept a put only
from the role that owns the key, under the run's namespace:

- coordinator: `robot/*/cmd`, `map`, `plan`, `mission`;
- agent X: `robot/X/report`, `robot/X/goto`, `robot/X/drive`, `robot/X/bids`, and in auction
  mode also `robot/X/cmd`, `map`, `plan`, `mission` (each peer commands its own robot, and the
  first live one speaks for the team);
- world (the world and camera processes): `robot/*/pose`, `robot/*/truth`, `robot/*/leds`,
  `camera/frame`;
- recorder, launcher: nothing but their log;
- router: anything, for it forwards the others' messages (and applies these rules itself);

and everyone may publish its own `log/<name>` and declare its own `alive/<name>` token.
Subscribing, querying and replying are open to every team member; a name outside the team
(or a session with no certificate of the team's CA) hears nothing and is heard by no one.

`make_certs` and `access_rules` are pure apart from the files the first writes.
"""

from __future__ import annotations

import datetime
import ipaddress
import json
import os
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
}


def says(role: str, coordination: str = "coordinator") -> list[str]:
    """What a role may put, as key suffixes under the namespace (`{me}` the sender's name),
    from the topic table (`base.messages.TOPICS`); its own log line is everyone's."""
    if role == "router":
        return ["**"]  # it forwards what every other role says
    auction = coordination == "auction"
    keys = []
    for topic in TOPICS:
        if topic.says == role or (role == "agent" and auction and topic.auction):
            own = role == "agent"  # an agent says only its own robot's keys
            keys.append(topic.key.replace("robot/*/", "robot/{me}/") if own else topic.key)
    return keys


#: Zenoh's message kinds other than data and liveliness tokens: open to the whole team.
OPEN = [
    "declare_subscriber",
    "declare_queryable",
    "query",
    "reply",
    "declare_liveliness_subscriber",
    "liveliness_query",
]
CA = "ca"


def role_of(name: str) -> str:
    return SERVICES.get(name, "agent")


def team_names(robots: list[str], *, camera: bool = False, recorder: bool = True) -> list[str]:
    """Every process name a launch needs a certificate for."""
    names = ["launcher", "world", "coordinator", "router"]
    names += ["camera"] if camera else []
    names += ["recorder"] if recorder else []
    return names + list(robots)


def access_rules(namespace: str, team: list[str], coordination: str = "coordinator") -> dict:
    """Zenoh's `access_control` block for a run: deny by default, then the table above."""
    ns = namespace.rstrip("/")
    rules: list[dict] = [
        {
            "id": "hear",  # anything may be sent to a team member: reading is open
            "permission": "allow",
            "flows": ["egress"],
            "messages": ["put", "delete", "liveliness_token"],
            "key_exprs": [f"{ns}/**"],
        },
        {
            "id": "open",
            "permission": "allow",
            "flows": ["ingress", "egress"],
            "messages": OPEN,
            "key_exprs": [f"{ns}/**"],
        },
    ]
    subjects: list[dict] = []
    policies: list[dict] = [{"rules": ["hear", "open"], "subjects": list(team)}]
    for name in team:
        role = role_of(name)
        keys = [f"{ns}/{k.format(me=name)}" for k in [*says(role, coordination), f"log/{name}"]]
        tokens = [f"{ns}/**"] if role == "router" else [f"{ns}/alive/{name}"]
        rules.append(
            {
                "id": f"say-{name}",
                "permission": "allow",
                "flows": ["ingress"],
                "messages": ["put", "delete"],
                "key_exprs": sorted(set(keys)),
            }
        )
        rules.append(
            {
                "id": f"alive-{name}",
                "permission": "allow",
                "flows": ["ingress"],
                "messages": ["liveliness_token"],
                "key_exprs": tokens,
            }
        )
        subjects.append({"id": name, "cert_common_names": [name]})
        policies.append({"rules": [f"say-{name}", f"alive-{name}"], "subjects": [name]})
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


def from_arg(path: str | None, me: str) -> Security | None:
    """A process's `--security FILE` option: None (plain TCP) when it was not given."""
    return None if path is None else Security.load(path, me)


def missing_certs(folder: Path, names: list[str]) -> list[str]:
    """The names (and the CA) a certificate folder lacks a certificate or a key for, once
    each."""
    no_cert = [n for n in [CA, *names] if not (folder / f"{n}.pem").is_file()]
    return no_cert + [n for n in names if n not in no_cert and not (folder / f"{n}.key").is_file()]


def make_certs(
    folder: Path, names: list[str], *, days: int = 365, addresses: list[str] = ()
) -> list[Path]:
    """A CA (kept if the folder has one) and, for every name, a P-256 key and a certificate with
    that common name, for both ends of a link; keys are written readable by their owner only.
    Returns the files written."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    folder.mkdir(parents=True, exist_ok=True)
    now = datetime.datetime.now(datetime.UTC)
    written: list[Path] = []

    def save_key(key: ec.EllipticCurvePrivateKey, path: Path) -> None:
        pem = key.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.NoEncryption(),
        )
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "wb") as out:
            out.write(pem)
        written.append(path)

    def subject(name: str) -> x509.Name:
        return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)])

    ca_pem, ca_key_file = folder / f"{CA}.pem", folder / f"{CA}.key"
    if ca_pem.is_file() and ca_key_file.is_file():
        ca_cert = x509.load_pem_x509_certificate(ca_pem.read_bytes())
        ca_key = serialization.load_pem_private_key(ca_key_file.read_bytes(), password=None)
        if not isinstance(ca_key, ec.EllipticCurvePrivateKey):
            raise InputError(f"{ca_key_file}: not an EC key made by `seeingeye certs`")
    else:
        ca_key = ec.generate_private_key(ec.SECP256R1())
        ca_cert = (
            x509.CertificateBuilder()
            .subject_name(subject("seeingeye team CA"))
            .issuer_name(subject("seeingeye team CA"))
            .public_key(ca_key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=days))
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(
                x509.KeyUsage(
                    digital_signature=True,
                    key_cert_sign=True,
                    crl_sign=True,
                    content_commitment=False,
                    key_encipherment=False,
                    data_encipherment=False,
                    key_agreement=False,
                    encipher_only=False,
                    decipher_only=False,
                ),
                critical=True,
            )
            .sign(ca_key, hashes.SHA256())
        )
        save_key(ca_key, ca_key_file)
        ca_pem.write_bytes(ca_cert.public_bytes(serialization.Encoding.PEM))
        written.append(ca_pem)
    alt: list[x509.GeneralName] = [x509.DNSName("localhost")]
    for address in ["127.0.0.1", *addresses]:
        try:
            alt.append(x509.IPAddress(ipaddress.ip_address(address)))
        except ValueError:  # a host's name
            alt.append(x509.DNSName(address))
    for name in names:
        key = ec.generate_private_key(ec.SECP256R1())
        cert = (
            x509.CertificateBuilder()
            .subject_name(subject(name))
            .issuer_name(ca_cert.subject)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=days))
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(
                x509.ExtendedKeyUsage(
                    [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]
                ),
                critical=False,
            )
            .add_extension(x509.SubjectAlternativeName(alt), critical=False)
            .sign(ca_key, hashes.SHA256())
        )
        save_key(key, folder / f"{name}.key")
        (folder / f"{name}.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
        written.append(folder / f"{name}.pem")
    return written
