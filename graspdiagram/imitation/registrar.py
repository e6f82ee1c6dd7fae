"""The production Registrar: the supervisor's learn step through registration/register.py into
the object store (one transaction; a refusal raises and stores nothing)."""

from __future__ import annotations

from graspdiagram.imitation.messages import Registrar, RegistrationRequest
from graspdiagram.registration.register import register_object
from graspdiagram.values import LearnedObject


def store_registrar(store, encoder=None, segmenter=None, config=None) -> Registrar:
    """A Registrar over registration.register.register_object writing to `store`."""
    def registrar(req: RegistrationRequest) -> LearnedObject:
        return register_object(
            req.name, req.object_view.rgb, req.grasp_view.rgb, req.object_view.depth,
            req.grasp_view.depth, req.intrinsics, req.object_view.X_WC, req.grasp_view.X_WC,
            store=store, encoder=encoder, segmenter=segmenter, hands=list(req.hands), config=config,
        ).learned

    return registrar
