"""MkDocs hook: the HTTP reference page (http.md), made from the api's own OpenAPI document at build time,
so the page can never drift from the routes: every operation with its id, parameters, body and answers."""

from __future__ import annotations

from mkdocs.structure.files import File

PAGE = "http.md"


def _openapi() -> dict:
    from api.app import create_app
    from services.settings import Settings
    from storage.memory import MemoryRepository

    # the document needs no database: an in-memory repository, and a URL that is never opened
    return create_app(Settings(database_url="sqlite:///unused.db"), MemoryRepository()).openapi()


def _schema_name(schema: dict) -> str:
    if "$ref" in schema:
        return schema["$ref"].rsplit("/", 1)[-1]
    if "anyOf" in schema:
        return " or ".join(_schema_name(s) for s in schema["anyOf"])
    if schema.get("type") == "array":
        return f"list of {_schema_name(schema.get('items', {}))}"
    if "enum" in schema:
        return " | ".join(f"`{v}`" for v in schema["enum"])
    if "const" in schema:
        return f"`{schema['const']}`"
    return schema.get("format", schema.get("type", "any"))


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def render(doc: dict) -> str:
    """The page's Markdown: a table of every operation, then each one's parameters, body and answers."""
    info = doc["info"]
    out = [
        "# HTTP reference",
        "",
        f"{info['title']} {info['version']}: every route under `/api/v1`, made from the served OpenAPI document",
        "(`/api/v1/openapi.json`; interactive at `/api/v1/docs`). A generated client names its functions by",
        "the operation ids (`runs-create` becomes `runs_create`).",
        "",
        "| operation id | method | path | summary |",
        "| --- | --- | --- | --- |",
    ]
    operations = [(path, method, op) for path, methods in doc["paths"].items() for method, op in methods.items()]
    for path, method, op in operations:
        out.append(
            f"| [`{op['operationId']}`](#{op['operationId']}) | {method.upper()} | `{path}` | "
            f"{_cell(op.get('summary', ''))} |"
        )
    for path, method, op in operations:
        out += ["", f"## {op['operationId']} {{ #{op['operationId']} }}", "", f"`{method.upper()} {path}`", ""]
        if op.get("description"):
            out += [op["description"].strip(), ""]
        params = op.get("parameters", [])
        if params:
            out += ["| parameter | in | type | required | description |", "| --- | --- | --- | --- | --- |"]
            for p in params:
                out.append(
                    f"| `{p['name']}` | {p['in']} | {_cell(_schema_name(p.get('schema', {})))} | "
                    f"{'yes' if p.get('required') else 'no'} | {_cell(p.get('description', ''))} |"
                )
            out.append("")
        body = op.get("requestBody")
        if body:
            kinds = ", ".join(f"{t}: {_schema_name(c.get('schema', {}))}" for t, c in body["content"].items())
            out += [f"Body: {_cell(kinds)}", ""]
        out += ["| status | answer |", "| --- | --- |"]
        for code, answer in op.get("responses", {}).items():
            kinds = ", ".join(f"{t}: {_schema_name(c.get('schema', {}))}" for t, c in answer.get("content", {}).items())
            out.append(
                f"| {code} | {_cell(answer.get('description', ''))}{' (' + _cell(kinds) + ')' if kinds else ''} |"
            )
    return "\n".join(out) + "\n"


def on_files(files, config):
    files.append(File.generated(config, PAGE, content=render(_openapi())))
    return files
