"""/api/v1/goal-images: upload a reference image for an image goal."""

from __future__ import annotations

import io
import warnings
from typing import Annotated

from fastapi import APIRouter, File, Path, UploadFile
from fastapi.responses import Response
from PIL import Image, UnidentifiedImageError

from app.api.deps import Auth, StoreDep
from app.api.errors import ApiProblem
from app.api.schemas import GoalImageOut, GoalShotIn
from missions.goalshots import GoalShotError, take_goal_shot

router = APIRouter(prefix="/goal-images", tags=["goal images"])

MAX_BYTES = 10 * 1024 * 1024  # 10 MB: a phone photo fits; anything larger is not a goal picture
MAX_SIDE = 8192  # px; also keeps a decompression bomb from reaching the decoder
MIN_SIDE = 32  # navcore.types.Goal.MIN_IMAGE_SIDE: smaller gives the VLM nothing to match


def _check_image(data: bytes) -> tuple[int, int, str]:
    if not data:
        raise ApiProblem(422, "the uploaded file is empty")
    if len(data) > MAX_BYTES:
        raise ApiProblem(422, f"the image is larger than 10 MB ({len(data) / 1e6:.1f} MB); send a smaller one")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data)) as im:
                w, h = im.size
                fmt = (im.format or "").upper()
                if max(w, h) > MAX_SIDE:
                    raise ApiProblem(422, f"the image is {w}x{h} px; at most {MAX_SIDE} px a side is accepted")
                if min(w, h) < MIN_SIDE:
                    raise ApiProblem(422, f"the image is {w}x{h} px; at least {MIN_SIDE} px a side is needed")
                im.load()  # decode fully: a truncated file fails here, not mid-mission
                im.convert("RGB")
    except ApiProblem:
        raise
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError, Image.DecompressionBombError,
            Image.DecompressionBombWarning, EOFError) as exc:
        raise ApiProblem(422, f"the file is not a decodable image ({type(exc).__name__})") from None
    if fmt not in ("PNG", "JPEG", "WEBP", "BMP", "GIF", "TIFF"):
        raise ApiProblem(422, f"image format {fmt or 'unknown'} is not accepted; send PNG or JPEG")
    return w, h, fmt


@router.post("", status_code=201, response_model=GoalImageOut, dependencies=[Auth],
             summary="Upload a goal image (multipart field 'file'; PNG or JPEG, <= 10 MB, <= 8192 px a side)")
async def upload(store: StoreDep, file: Annotated[UploadFile, File(description="the reference image")]) -> GoalImageOut:
    data = await file.read(MAX_BYTES + 1)
    w, h, fmt = _check_image(data)
    if fmt not in ("PNG", "JPEG"):  # store one of the two formats every consumer reads
        buf = io.BytesIO()
        with Image.open(io.BytesIO(data)) as im:
            im.convert("RGB").save(buf, format="PNG")
        data = buf.getvalue()
    art = store.put_blob(data, kind="goal_image", width=w, height=h)
    return GoalImageOut(image_id=art.sha256, sha256=art.sha256, width=w, height=h, media_type=art.media_type)


@router.post("/sample", status_code=201, response_model=GoalImageOut, dependencies=[Auth],
             summary="Take a goal picture of an object inside a simulated house (for image goals in the simulator)")
def sample(body: GoalShotIn, store: StoreDep) -> GoalImageOut:
    try:
        png, shot, (w, h) = take_goal_shot(body.seed, body.category, body.pick)
    except GoalShotError as exc:
        raise ApiProblem(422, str(exc)) from None
    except ImportError:
        raise ApiProblem(503, "the embedded simulator is not installed on this server") from None
    art = store.put_blob(png, kind="goal_image", width=w, height=h, meta=shot.meta())
    return GoalImageOut(image_id=art.sha256, sha256=art.sha256, width=w, height=h, media_type=art.media_type,
                        scene_seed=shot.seed, category=shot.category)


@router.get("/{image_id}", response_class=Response, summary="An uploaded goal image",
            responses={200: {"content": {"image/png": {}, "image/jpeg": {}}}})
def get_image(image_id: Annotated[str, Path(pattern="^[0-9a-f]{64}$")], store: StoreDep) -> Response:
    art = store.artifact(image_id, kind="goal_image")
    data = store.read_blob(image_id) if art else None
    if art is None or data is None:
        raise ApiProblem(404, f"no goal image {image_id[:12]}...")
    return Response(data, media_type=art.media_type)
